#include "ContextCheckpoint.h"
#include "MembraneForce.h"
#include "internal/CheckpointIO.h"
#include "internal/MembraneForceImpl.h"
#include "openmm/OpenMMException.h"
#include "openmm/System.h"
#include <sstream>
#include <vector>

using namespace VesiclePlugin;
using OpenMM::OpenMMException;

namespace {

// The frame of a whole-Context checkpoint: this magic number ("OVcontxt") and format version.
const uint64_t CONTEXT_MAGIC = 0x7478746e6f43564fULL;
const int64_t CONTEXT_FORMAT = 1;
const char* WHO = "openmmvesicle context";

void writeBytes(std::ostream& out, const std::string& bytes) {
    checkpoint::write(out, (uint64_t) bytes.size());
    out.write(bytes.data(), bytes.size());
}

std::string readBytes(std::istream& in, uint64_t limit) {
    uint64_t n;
    checkpoint::read(in, n, WHO);
    if (n > limit)
        throw OpenMMException(std::string(WHO) + ": the checkpoint is corrupted (a part of " + std::to_string(n) +
                              " bytes)");
    std::string bytes(n, '\0');
    in.read(&bytes[0], (std::streamsize) n);
    if (!in)
        throw OpenMMException(std::string(WHO) + ": the checkpoint is truncated");
    return bytes;
}

/** The MembraneForces of the Context's System, in force order. */
std::vector<MembraneForce*> membraneForces(OpenMM::Context& context) {
    std::vector<MembraneForce*> forces;
    const OpenMM::System& system = context.getSystem();
    for (int i = 0; i < system.getNumForces(); i++)
        if (const MembraneForce* f = dynamic_cast<const MembraneForce*>(&system.getForce(i)))
            forces.push_back(const_cast<MembraneForce*>(f)); // the Context's state changes, not the force
    return forces;
}

} // namespace

std::string VesiclePlugin::createContextCheckpoint(OpenMM::Context& context) {
    std::ostringstream payload(std::ios::binary);
    std::ostringstream openmm(std::ios::binary);
    context.createCheckpoint(openmm);
    writeBytes(payload, openmm.str());
    const std::vector<MembraneForce*> forces = membraneForces(context);
    checkpoint::write(payload, (int64_t) forces.size());
    for (MembraneForce* force : forces)
        writeBytes(payload, force->createCheckpoint(context));
    std::ostringstream out(std::ios::binary);
    checkpoint::writeFramed(out, CONTEXT_MAGIC, CONTEXT_FORMAT, payload.str());
    return out.str();
}

void VesiclePlugin::loadContextCheckpoint(OpenMM::Context& context, const std::string& data) {
    std::istringstream in(data, std::ios::binary);
    std::istringstream payload(checkpoint::readFramed(in, CONTEXT_MAGIC, CONTEXT_FORMAT, WHO), std::ios::binary);
    const std::string openmm = readBytes(payload, data.size());
    int64_t count;
    checkpoint::read(payload, count, WHO);
    const std::vector<MembraneForce*> forces = membraneForces(context);
    if (count != (int64_t) forces.size())
        throw OpenMMException(std::string(WHO) + ": the checkpoint holds " + std::to_string(count) +
                              " MembraneForces, the Context's System " + std::to_string(forces.size()) +
                              " (another System, or the checkpoint is corrupted)");
    std::vector<std::string> states;
    for (int64_t i = 0; i < count; i++)
        states.push_back(readBytes(payload, data.size()));
    if (payload.peek() != std::char_traits<char>::eof())
        throw OpenMMException(std::string(WHO) + ": the checkpoint is corrupted (bytes after its end)");
    for (const std::string& state : states) {
        // Check every frame before loading anything.
        std::istringstream s(state, std::ios::binary);
        checkpoint::readFramed(s, MembraneForceImpl::CHECKPOINT_MAGIC, MembraneForceImpl::CHECKPOINT_FORMAT, "MembraneForce");
    }
    std::istringstream openmmStream(openmm, std::ios::binary);
    context.loadCheckpoint(openmmStream);
    for (size_t i = 0; i < forces.size(); i++)
        forces[i]->loadCheckpoint(context, states[i]);
}
