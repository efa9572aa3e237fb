#include "ReferenceVesicleKernels.h"
#include "openmm/KernelFactory.h"
#include "openmm/OpenMMException.h"
#include "openmm/Platform.h"

using namespace VesiclePlugin;
using namespace OpenMM;

namespace {

class ReferenceVesicleKernelFactory : public KernelFactory {
public:
    KernelImpl* createKernelImpl(std::string name, const Platform& platform, ContextImpl& context) const {
        if (name == CalcMembraneForceKernel::Name())
            return new ReferenceCalcMembraneForceKernel(name, platform);
        if (name == IntegrateMPCDStepKernel::Name())
            return new ReferenceIntegrateMPCDStepKernel(name, platform, context);
        throw OpenMMException("openmm-vesicle: the Reference plugin has no kernel '" + name + "'");
    }
};

} // namespace

// Registers the Reference kernels on every Reference-derived platform that has no kernels of ours yet.
// dynamic_cast<ReferencePlatform*> also matches the CPU platform; the CPU plugin, if loaded first, has
// registered its own kernels there, which supportsKernels() detects.
extern "C" OPENMM_EXPORT void registerVesicleReferenceKernelFactories() {
    const std::vector<std::string> names = {CalcMembraneForceKernel::Name(), IntegrateMPCDStepKernel::Name()};
    for (int i = 0; i < Platform::getNumPlatforms(); i++) {
        Platform& platform = Platform::getPlatform(i);
        if (dynamic_cast<ReferencePlatform*>(&platform) != nullptr && !platform.supportsKernels(names)) {
            ReferenceVesicleKernelFactory* factory = new ReferenceVesicleKernelFactory();
            for (const std::string& name : names)
                platform.registerKernelFactory(name, factory);
        }
    }
}

extern "C" OPENMM_EXPORT void registerKernelFactories() {
    registerVesicleReferenceKernelFactories();
}

extern "C" OPENMM_EXPORT void registerPlatforms() {}
