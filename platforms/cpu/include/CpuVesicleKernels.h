#ifndef VESICLE_CPU_KERNELS_H_
#define VESICLE_CPU_KERNELS_H_

#include "ReferenceVesicleKernels.h"
#include "CpuPlatform.h"

namespace VesiclePlugin {

/** Runs MembraneCalculator stages on the CPU platform's ThreadPool (its "Threads" property). */
class ThreadPoolExecutor : public Executor {
public:
    explicit ThreadPoolExecutor(OpenMM::ThreadPool& pool) : pool(pool) {}
    int numThreads() const override { return pool.getNumThreads(); }
    void run(const std::function<void(int)>& fn) override {
        if (pool.getNumThreads() == 1) {
            fn(0); // no hand-off to a worker thread and back
            return;
        }
        pool.execute([&fn](OpenMM::ThreadPool&, int thread) { fn(thread); });
        pool.waitForThreads();
    }

private:
    OpenMM::ThreadPool& pool;
};

/** MembraneForce on the CPU platform: the Reference kernel's stages, split over threads. */
class CpuCalcMembraneForceKernel : public ReferenceCalcMembraneForceKernel {
public:
    CpuCalcMembraneForceKernel(std::string name, const OpenMM::Platform& platform, OpenMM::ContextImpl& context)
        : ReferenceCalcMembraneForceKernel(name, platform),
          threads(OpenMM::CpuPlatform::getPlatformData(context).threads) {}

protected:
    Executor& executor(OpenMM::ContextImpl& context) override {
        return threads;
    }

private:
    ThreadPoolExecutor threads;
};

/** MPCDIntegrator on the CPU platform: the Reference kernel's streaming and collisions, split over threads. */
class CpuIntegrateMPCDStepKernel : public ReferenceIntegrateMPCDStepKernel {
public:
    CpuIntegrateMPCDStepKernel(std::string name, const OpenMM::Platform& platform, OpenMM::ContextImpl& context)
        : ReferenceIntegrateMPCDStepKernel(name, platform, context),
          threads(OpenMM::CpuPlatform::getPlatformData(context).threads) {}

protected:
    Executor& executor(OpenMM::ContextImpl& context) override {
        return threads;
    }

private:
    ThreadPoolExecutor threads;
};

} // namespace VesiclePlugin

#endif
