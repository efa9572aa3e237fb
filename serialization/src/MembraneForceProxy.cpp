#include "MembraneForceProxy.h"
#include "MPCDIntegrator.h"
#include "MPCDIntegratorProxy.h"
#include "MembraneForce.h"
#include "openmm/OpenMMException.h"
#include "openmm/serialization/SerializationNode.h"
#include <memory>

using namespace VesiclePlugin;
using namespace OpenMM;

MembraneForceProxy::MembraneForceProxy() : SerializationProxy("MembraneForce") {}

void MembraneForceProxy::serialize(const void* object, SerializationNode& node) const {
    node.setIntProperty("version", 1);
    const MembraneForce& force = *reinterpret_cast<const MembraneForce*>(object);
    node.setIntProperty("forceGroup", force.getForceGroup());
    node.setStringProperty("name", force.getName());
    node.setDoubleProperty("kappa", force.getBendingRigidity());
    double energy, lmin, lc1, lc0, lmax, b;
    force.getTetherParameters(energy, lmin, lc1, lc0, lmax, b);
    SerializationNode& tether = node.createChildNode("Tether");
    tether.setDoubleProperty("energy", energy).setDoubleProperty("lmin", lmin).setDoubleProperty("lc1", lc1);
    tether.setDoubleProperty("lc0", lc0).setDoubleProperty("lmax", lmax).setDoubleProperty("b", b);
    double flipKT, flipAttempts;
    int flipInterval;
    force.getBondFlips(flipKT, flipAttempts, flipInterval);
    node.createChildNode("BondFlips").setDoubleProperty("kT", flipKT).setDoubleProperty("attemptsPerBond", flipAttempts)
        .setIntProperty("interval", flipInterval).setIntProperty("seed", force.getBondFlipSeed());
    SerializationNode& membranes = node.createChildNode("Membranes");
    for (int m = 0; m < force.getNumMembranes(); m++) {
        double kA, A0, kV, V0;
        force.getAreaConstraint(m, kA, A0);
        force.getVolumeConstraint(m, kV, V0);
        membranes.createChildNode("Membrane").setDoubleProperty("kA", kA).setDoubleProperty("A0", A0)
            .setDoubleProperty("kV", kV).setDoubleProperty("V0", V0);
    }
    SerializationNode& triangles = node.createChildNode("Triangles");
    for (int t = 0; t < force.getNumTriangles(); t++) {
        int p1, p2, p3, membrane;
        force.getTriangleParameters(t, p1, p2, p3, membrane);
        triangles.createChildNode("Triangle").setIntProperty("p1", p1).setIntProperty("p2", p2)
            .setIntProperty("p3", p3).setIntProperty("m", membrane);
    }
}

void* MembraneForceProxy::deserialize(const SerializationNode& node) const {
    if (node.getIntProperty("version") != 1)
        throw OpenMMException("MembraneForce: unsupported XML version " + std::to_string(node.getIntProperty("version")));
    std::unique_ptr<MembraneForce> force(new MembraneForce());
    force->setForceGroup(node.getIntProperty("forceGroup", 0));
    force->setName(node.getStringProperty("name", force->getName()));
    force->setBendingRigidity(node.getDoubleProperty("kappa"));
    const SerializationNode& tether = node.getChildNode("Tether");
    force->setTetherParameters(tether.getDoubleProperty("energy"), tether.getDoubleProperty("lmin"),
                               tether.getDoubleProperty("lc1"), tether.getDoubleProperty("lc0"),
                               tether.getDoubleProperty("lmax"), tether.getDoubleProperty("b"));
    for (const SerializationNode& child : node.getChildren())
        if (child.getName() == "BondFlips") {
            if (child.getDoubleProperty("kT") > 0)
                force->setBondFlips(child.getDoubleProperty("kT"), child.getDoubleProperty("attemptsPerBond"),
                                    child.getIntProperty("interval"));
            force->setBondFlipSeed(child.getIntProperty("seed"));
        }
    const auto& membranes = node.getChildNode("Membranes").getChildren();
    for (int m = 0; m < (int) membranes.size(); m++) {
        force->setAreaConstraint(membranes[m].getDoubleProperty("kA"), membranes[m].getDoubleProperty("A0"), m);
        force->setVolumeConstraint(membranes[m].getDoubleProperty("kV"), membranes[m].getDoubleProperty("V0"), m);
    }
    for (const SerializationNode& t : node.getChildNode("Triangles").getChildren())
        force->addTriangle(t.getIntProperty("p1"), t.getIntProperty("p2"), t.getIntProperty("p3"), t.getIntProperty("m"));
    return force.release();
}

// Registers the proxies when the library is loaded, so that openmm.XmlSerializer knows our classes from
// any program that has loaded the plugin folder.
extern "C" __attribute__((constructor)) void registerVesicleSerializationProxies() {
    SerializationProxy::registerProxy(typeid(MembraneForce), new MembraneForceProxy());
    SerializationProxy::registerProxy(typeid(MPCDIntegrator), new MPCDIntegratorProxy());
}
