#ifndef VESICLE_CPU_KERNELS_H_
#define VESICLE_CPU_KERNELS_H_

#include "ReferenceVesicleKernels.h"
#include "CpuPlatform.h"
#include "SpinningExecutor.h"

namespace VesiclePlugin {

/**
 * The executor of the CPU kernels of a Context: as many threads as the platform's "Threads" property, the
 * process's SpinningExecutor for that count (shared by the force and integrator kernels).
 */
inline std::shared_ptr<SpinningExecutor> cpuExecutor(OpenMM::ContextImpl& context) {
    return SpinningExecutor::shared(OpenMM::CpuPlatform::getPlatformData(context).threads.getNumThreads());
}

/** MembraneForce on the CPU platform: the Reference kernel's stages, split over threads. */
class CpuCalcMembraneForceKernel : public ReferenceCalcMembraneForceKernel {
public:
    CpuCalcMembraneForceKernel(std::string name, const OpenMM::Platform& platform, OpenMM::ContextImpl& context)
        : ReferenceCalcMembraneForceKernel(name, platform), threads(cpuExecutor(context)) {}

protected:
    Executor& executor(OpenMM::ContextImpl& context) override {
        return *threads;
    }

private:
    std::shared_ptr<SpinningExecutor> threads;
};

/** MPCDIntegrator on the CPU platform: the Reference kernel's streaming and collisions, split over threads. */
class CpuIntegrateMPCDStepKernel : public ReferenceIntegrateMPCDStepKernel {
public:
    CpuIntegrateMPCDStepKernel(std::string name, const OpenMM::Platform& platform, OpenMM::ContextImpl& context)
        : ReferenceIntegrateMPCDStepKernel(name, platform, context), threads(cpuExecutor(context)) {}

protected:
    Executor& executor(OpenMM::ContextImpl& context) override {
        return *threads;
    }

private:
    std::shared_ptr<SpinningExecutor> threads;
};

} // namespace VesiclePlugin

#endif
