#ifndef VESICLE_REFERENCE_KERNELS_H_
#define VESICLE_REFERENCE_KERNELS_H_

#include "VesicleKernels.h"
#include "internal/MembraneCalculator.h"
#include "openmm/internal/ContextImpl.h"
#include "ReferencePlatform.h"

namespace VesiclePlugin {

/** The positions, forces and other data of a Reference-derived platform (Reference and CPU). */
inline OpenMM::ReferencePlatform::PlatformData& referenceData(OpenMM::ContextImpl& context) {
    return *reinterpret_cast<OpenMM::ReferencePlatform::PlatformData*>(context.getPlatformData());
}

/**
 * MembraneForce on the Reference platform: the plain, serial evaluation of the MembraneCalculator stages.
 * The CPU kernel derives from it and only replaces the executor that runs the stages.
 */
class ReferenceCalcMembraneForceKernel : public CalcMembraneForceKernel {
public:
    ReferenceCalcMembraneForceKernel(std::string name, const OpenMM::Platform& platform)
        : CalcMembraneForceKernel(name, platform) {}
    void initialize(const OpenMM::System& system, const MembraneForce& force) override {
        calculator.initialize(force, system.getNumParticles());
    }
    double execute(OpenMM::ContextImpl& context, bool includeForces, bool includeEnergy) override {
        auto& data = referenceData(context);
        return calculator.compute(*data.positions, includeForces ? data.forces : nullptr, executor(context));
    }
    void copyParametersToContext(OpenMM::ContextImpl& context, const MembraneForce& force) override {
        calculator.setParameters(MembraneModelParameters::fromForce(force));
    }
    std::vector<MembraneMeasurements> getMeasurements(OpenMM::ContextImpl& context) override {
        return calculator.measure(*referenceData(context).positions);
    }
    std::vector<int> getTriangles() const override {
        return calculator.getMesh().getTriangles();
    }
    void setTriangles(const std::vector<int>& triangles) override {
        MembraneMesh mesh = calculator.getMesh();
        mesh.setTriangles(triangles);
        calculator.setMesh(mesh);
    }

protected:
    /** How the stages run: inline, one thread. */
    virtual MembraneCalculator::Executor& executor(OpenMM::ContextImpl& context) {
        return serial;
    }
    MembraneCalculator calculator;

private:
    MembraneCalculator::Executor serial;
};

} // namespace VesiclePlugin

#endif
