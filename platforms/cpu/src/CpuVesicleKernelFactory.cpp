#include "CpuVesicleKernels.h"
#include "openmm/KernelFactory.h"
#include "openmm/OpenMMException.h"

using namespace VesiclePlugin;
using namespace OpenMM;

namespace {

class CpuVesicleKernelFactory : public KernelFactory {
public:
    KernelImpl* createKernelImpl(std::string name, const Platform& platform, ContextImpl& context) const {
        if (name == CalcMembraneForceKernel::Name())
            return new CpuCalcMembraneForceKernel(name, platform, context);
        if (name == IntegrateMPCDStepKernel::Name())
            return new CpuIntegrateMPCDStepKernel(name, platform, context);
        throw OpenMMException("openmm-vesicle: the CPU plugin has no kernel '" + name + "'");
    }
};

} // namespace

// Registers the CPU kernels on the CPU platform only.
extern "C" OPENMM_EXPORT void registerVesicleCpuKernelFactories() {
    for (int i = 0; i < Platform::getNumPlatforms(); i++) {
        Platform& platform = Platform::getPlatform(i);
        if (dynamic_cast<CpuPlatform*>(&platform) != nullptr) {
            CpuVesicleKernelFactory* factory = new CpuVesicleKernelFactory();
            platform.registerKernelFactory(CalcMembraneForceKernel::Name(), factory);
            platform.registerKernelFactory(IntegrateMPCDStepKernel::Name(), factory);
        }
    }
}

extern "C" OPENMM_EXPORT void registerKernelFactories() {
    registerVesicleCpuKernelFactories();
}

// Without this, dlsym would find libOpenMMCPU's registerPlatforms and register a second CPU platform.
extern "C" OPENMM_EXPORT void registerPlatforms() {}
