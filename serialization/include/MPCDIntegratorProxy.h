#ifndef VESICLE_MPCD_INTEGRATOR_PROXY_H_
#define VESICLE_MPCD_INTEGRATOR_PROXY_H_

#include "openmm/serialization/SerializationProxy.h"

namespace VesiclePlugin {

/** XML serialization of MPCDIntegrator: its parameters (the solvent itself goes into checkpoints). */
class MPCDIntegratorProxy : public OpenMM::SerializationProxy {
public:
    MPCDIntegratorProxy();
    void serialize(const void* object, OpenMM::SerializationNode& node) const;
    void* deserialize(const OpenMM::SerializationNode& node) const;
};

} // namespace VesiclePlugin

#endif
