#ifndef VESICLE_CONTEXT_CHECKPOINT_H_
#define VESICLE_CONTEXT_CHECKPOINT_H_

#include "openmm/Context.h"
#include <string>

namespace VesiclePlugin {

/**
 * A checkpoint of a whole Context that holds the triangulation under every integrator: OpenMM's own
 * Context::createCheckpoint() (positions, velocities, box, parameters, and the integrator's state: under
 * MPCDIntegrator the solvent too) followed by MembraneForce::createCheckpoint() of every MembraneForce of the
 * System, in force order, all in one frame with a format version and a checksum (internal/CheckpointIO.h). Use it
 * instead of Context::createCheckpoint() when bond flips run under VerletIntegrator, LangevinIntegrator or any
 * integrator other than MPCDIntegrator. The Python package offers it as openmmvesicle.io.save_checkpoint().
 */
OPENMM_EXPORT std::string createContextCheckpoint(OpenMM::Context& context);

/**
 * Restore a checkpoint of createContextCheckpoint() into a Context of the same System, on the same platform.
 * The frame and every MembraneForce's frame are checked before anything is loaded: a damaged or cut checkpoint
 * raises an OpenMMException saying "corrupted" or "truncated"; one of another System (another number of
 * MembraneForces or triangles) raises too. (openmmvesicle.io.load_checkpoint() in Python.)
 */
OPENMM_EXPORT void loadContextCheckpoint(OpenMM::Context& context, const std::string& checkpointData);

} // namespace VesiclePlugin

#endif
