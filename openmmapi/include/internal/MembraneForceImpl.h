#ifndef VESICLE_MEMBRANE_FORCE_IMPL_H_
#define VESICLE_MEMBRANE_FORCE_IMPL_H_

#include "MembraneForce.h"
#include "VesicleKernels.h"
#include "openmm/Kernel.h"
#include "openmm/internal/ForceImpl.h"
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace VesiclePlugin {

/** The life of a MembraneForce in a Context: it checks the force against the System and runs its kernel. */
class MembraneForceImpl : public OpenMM::ForceImpl {
public:
    MembraneForceImpl(const MembraneForce& owner) : owner(owner) {}
    void initialize(OpenMM::ContextImpl& context);
    const MembraneForce& getOwner() const { return owner; }
    /** Runs the automatic bond flips every interval steps (the barostat pattern). */
    void updateContextState(OpenMM::ContextImpl& context, bool& forcesInvalid);
    int flipBonds(OpenMM::ContextImpl& context, int attempts);
    void getFlipStatistics(long long& attempted, long long& accepted) const;
    void setFlipVeto(FlipVeto* veto);
    /**
     * The Context's state of this force (triangles, random state of the flips). OpenMM 7.7 gives forces no
     * checkpoint hook, so integrators that own checkpoints (MPCDIntegrator) call these for every MembraneForce.
     */
    void writeState(std::ostream& stream) const;
    void readState(std::istream& stream);
    /** Write (read) the state of every MembraneForce of a Context, in force order. */
    static void writeAll(const OpenMM::ContextImpl& context, std::ostream& stream);
    static void readAll(OpenMM::ContextImpl& context, std::istream& stream);
    /** The tether and excluded-volume terms alone (CalcMembraneForceKernel::computeTethers). */
    double computeTethers(OpenMM::ContextImpl& context, std::vector<OpenMM::Vec3>& forces, std::string* failure);
    /** CalcMembraneForceKernel::selectSteepTethers and computeSteepTethers. */
    void selectSteepTethers(OpenMM::ContextImpl& context, double margin, std::vector<int>& particles);
    double computeSteepTethers(OpenMM::ContextImpl& context, std::vector<OpenMM::Vec3>& forces, std::string* failure,
                               int cluster = -1);
    int getNumSteepClusters(OpenMM::ContextImpl& context);
    void getSteepCluster(OpenMM::ContextImpl& context, int cluster, std::vector<int>& particles);
    /** All other terms (CalcMembraneForceKernel::computeSmooth). */
    double computeSmooth(OpenMM::ContextImpl& context, std::vector<OpenMM::Vec3>& forces);
    double calcForcesAndEnergy(OpenMM::ContextImpl& context, bool includeForces, bool includeEnergy, int groups);
    std::map<std::string, double> getDefaultParameters() { return {}; }
    std::vector<std::string> getKernelNames() { return {CalcMembraneForceKernel::Name()}; }
    std::vector<std::pair<int, int>> getBondedParticles() const;
    void updateParametersInContext(OpenMM::ContextImpl& context);
    std::vector<MembraneMeasurements> getMeasurements(OpenMM::ContextImpl& context);
    std::vector<int> getTriangles() const;
    void setTriangles(const std::vector<int>& triangles);

private:
    const MembraneForce& owner;
    OpenMM::Kernel kernel;
};

} // namespace VesiclePlugin

#endif
