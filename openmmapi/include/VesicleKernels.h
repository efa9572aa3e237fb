#ifndef VESICLE_KERNELS_H_
#define VESICLE_KERNELS_H_

#include "MPCDIntegrator.h"
#include "MembraneForce.h"
#include "openmm/KernelImpl.h"
#include "openmm/Vec3.h"
#include "openmm/System.h"
#include <iosfwd>
#include <string>
#include <vector>

namespace OpenMM {
class ContextImpl;
}

namespace VesiclePlugin {

struct FlipVeto;

/**
 * The kernel that computes MembraneForce: the only thing a platform implements for it.
 * It holds the Context's copy of the triangulation.
 */
class CalcMembraneForceKernel : public OpenMM::KernelImpl {
public:
    static std::string Name() { return "CalcMembraneForce"; }
    CalcMembraneForceKernel(std::string name, const OpenMM::Platform& platform) : OpenMM::KernelImpl(name, platform) {}
    /** Take the triangulation and parameters of force (already checked against system). */
    virtual void initialize(const OpenMM::System& system, const MembraneForce& force) = 0;
    /** Add the forces (if includeForces) to the Context's force array and return the energy (kJ/mol). */
    virtual double execute(OpenMM::ContextImpl& context, bool includeForces, bool includeEnergy) = 0;
    /**
     * Add only the tether and excluded-volume forces to forces (indexed by System particle) and return their
     * energy, infinite (with failure set to a message naming the pair) if a bond or pair has crossed its limit.
     */
    virtual double computeTethers(OpenMM::ContextImpl& context, std::vector<OpenMM::Vec3>& forces,
                                  std::string* failure) = 0;
    /**
     * Choose the tether interactions that can act while no vertex moves farther than half its margin (nm), and
     * append the System particles they involve to particles. margins holds a margin per System particle (its
     * own speed's); on return each vertex of this force holds the largest margin of itself and its bonded
     * neighbours, which the choice assumed.
     */
    virtual void selectSteepTethers(OpenMM::ContextImpl& context, std::vector<double>& margins, std::vector<int>& particles) = 0;
    /** computeTethers() over those alone: all, or (cluster >= 0) one cluster's (see getSteepCluster()). */
    virtual double computeSteepTethers(OpenMM::ContextImpl& context, std::vector<OpenMM::Vec3>& forces,
                                       std::string* failure, int cluster = -1) = 0;
    /** The number of clusters (groups sharing no vertex) of the interactions chosen by selectSteepTethers(). */
    virtual int getNumSteepClusters(OpenMM::ContextImpl& context) = 0;
    /** The System particles of one cluster. */
    virtual void getSteepCluster(OpenMM::ContextImpl& context, int cluster, std::vector<int>& particles) = 0;
    /** Add the forces of all other terms (bending, area and volume constraints) and return their energy. */
    virtual double computeSmooth(OpenMM::ContextImpl& context, std::vector<OpenMM::Vec3>& forces) = 0;
    /** Copy the force's parameters (not its triangles) into the kernel. */
    virtual void copyParametersToContext(OpenMM::ContextImpl& context, const MembraneForce& force) = 0;
    /** Area, volume and energy terms of every membrane at the current positions. */
    virtual std::vector<MembraneMeasurements> getMeasurements(OpenMM::ContextImpl& context) = 0;
    /** The current triangles, 3 System particle indices each, in the force's triangle order. */
    virtual std::vector<int> getTriangles() const = 0;
    /** Replace the current triangles (same layout as getTriangles()). */
    virtual void setTriangles(const std::vector<int>& triangles) = 0;
    /** Try attempts Monte Carlo bond flips at the force's flip kT; returns the number accepted. */
    virtual int flipBonds(OpenMM::ContextImpl& context, int attempts) = 0;
    virtual void getFlipStatistics(long long& attempted, long long& accepted) const = 0;
    /** A test that may forbid flips (owned by the caller; nullptr for none). */
    virtual void setFlipVeto(FlipVeto* veto) = 0;
    /** Write and read the state a Context adds to the force: the triangles, the flips' random state and counts. */
    virtual void writeState(std::ostream& stream) const = 0;
    virtual void readState(std::istream& stream) = 0;
};

/**
 * The kernel of MPCDIntegrator: it owns the solvent, moves the System's particles by velocity Verlet and runs
 * the streaming and collisions.
 */
class IntegrateMPCDStepKernel : public OpenMM::KernelImpl {
public:
    static std::string Name() { return "IntegrateMPCDStep"; }
    IntegrateMPCDStepKernel(std::string name, const OpenMM::Platform& platform) : OpenMM::KernelImpl(name, platform) {}
    /** Check the System and the integrator's parameters against each other and fill the solvent. */
    virtual void initialize(const OpenMM::System& system, const MPCDIntegrator& integrator,
                            const std::vector<double>& positions, const std::vector<double>& velocities) = 0;
    /**
     * Called before each step's updateContextState(), where bond flips happen: the flips' veto must know which
     * solvent particles are near the membranes already at the first step.
     */
    virtual void prepareStep(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator) = 0;
    /** One velocity-Verlet step, followed by streaming and a collision when one is due. */
    virtual void execute(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator, bool& forcesValid) = 0;
    /** The kinetic energy of the System's particles (kJ/mol). */
    virtual double computeKineticEnergy(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator) = 0;
    /** The user has set new positions for the System's particles. */
    virtual void positionsChanged() = 0;
    virtual int getNumSolventParticles() const = 0;
    virtual std::vector<double> getSolventPositions() const = 0;
    virtual std::vector<double> getSolventVelocities() const = 0;
    virtual void setSolventPositions(const std::vector<double>& positions) = 0;
    virtual void setSolventVelocities(const std::vector<double>& velocities) = 0;
    virtual double getSolventKineticEnergy() const = 0;
    virtual long long getNumCollisions() const = 0;
    virtual long long getNumMembraneBounces() const = 0;
    virtual double getShearOffset() const = 0;
    virtual long long getShearStress(double& kinetic, double& collisional) const = 0;
    virtual long long getNumSubdividedSteps() const = 0;
    virtual void resetShearStress() = 0;
    virtual void createCheckpoint(std::ostream& stream) const = 0;
    virtual void loadCheckpoint(std::istream& stream) = 0;
};

} // namespace VesiclePlugin

#endif
