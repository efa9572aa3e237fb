#include "MembraneForce.h"
#include "openmm/OpenMMException.h"
#include "openmm/serialization/XmlSerializer.h"
#include <gtest/gtest.h>
#include <memory>
#include <sstream>

using namespace VesiclePlugin;
using namespace OpenMM;

TEST(SerializeMembraneForce, RoundTripKeepsEveryParameter) {
    MembraneForce force;
    force.setForceGroup(3);
    force.setName("membranes");
    force.setBendingRigidity(17.5);
    force.setTetherParameters(1.25, 0.6, 0.8, 1.1, 1.4, 0.9);
    force.addTriangle(0, 1, 2);
    force.addTriangle(3, 4, 5, 2);
    force.setAreaConstraint(100.0, 400.0, 0);
    force.setVolumeConstraint(80.0, 300.0, 2);
    std::stringstream buffer;
    XmlSerializer::serialize<MembraneForce>(&force, "Force", buffer);
    std::unique_ptr<MembraneForce> copy(XmlSerializer::deserialize<MembraneForce>(buffer));
    EXPECT_EQ(copy->getForceGroup(), 3);
    EXPECT_EQ(copy->getName(), "membranes");
    EXPECT_EQ(copy->getBendingRigidity(), 17.5);
    double e, lmin, lc1, lc0, lmax, b;
    copy->getTetherParameters(e, lmin, lc1, lc0, lmax, b);
    EXPECT_EQ(e, 1.25);
    EXPECT_EQ(lmin, 0.6);
    EXPECT_EQ(lc1, 0.8);
    EXPECT_EQ(lc0, 1.1);
    EXPECT_EQ(lmax, 1.4);
    EXPECT_EQ(b, 0.9);
    ASSERT_EQ(copy->getNumMembranes(), 3);
    ASSERT_EQ(copy->getNumTriangles(), 2);
    int p1, p2, p3, m;
    copy->getTriangleParameters(1, p1, p2, p3, m);
    EXPECT_EQ(p1, 3);
    EXPECT_EQ(p2, 4);
    EXPECT_EQ(p3, 5);
    EXPECT_EQ(m, 2);
    double k, target;
    copy->getAreaConstraint(0, k, target);
    EXPECT_EQ(k, 100.0);
    EXPECT_EQ(target, 400.0);
    copy->getVolumeConstraint(2, k, target);
    EXPECT_EQ(k, 80.0);
    EXPECT_EQ(target, 300.0);
    copy->getVolumeConstraint(1, k, target);
    EXPECT_EQ(k, 0.0);
}

TEST(SerializeMembraneForce, UnknownVersionRaises) {
    std::stringstream xml("<Force type=\"MembraneForce\" version=\"99\"/>");
    EXPECT_THROW(XmlSerializer::deserialize<MembraneForce>(xml), OpenMMException);
}
