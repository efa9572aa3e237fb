#ifndef VESICLE_MEMBRANE_FORCE_PROXY_H_
#define VESICLE_MEMBRANE_FORCE_PROXY_H_

#include "openmm/serialization/SerializationProxy.h"

namespace VesiclePlugin {

/** XML serialization of MembraneForce (its parameters and its triangles as defined in the force). */
class MembraneForceProxy : public OpenMM::SerializationProxy {
public:
    MembraneForceProxy();
    void serialize(const void* object, OpenMM::SerializationNode& node) const;
    void* deserialize(const OpenMM::SerializationNode& node) const;
};

} // namespace VesiclePlugin

#endif
