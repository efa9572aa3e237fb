#include "MembraneForce.h"
#include "internal/MembraneForceImpl.h"
#include "openmm/OpenMMException.h"
#include "openmm/internal/ContextImpl.h"
#include <cmath>
#include <string>

using namespace VesiclePlugin;
using OpenMM::OpenMMException;

namespace {

void requireNonNegative(double value, const std::string& what) {
    if (!(value >= 0) || !std::isfinite(value))
        throw OpenMMException("MembraneForce: " + what + " must be finite and non-negative (got " + std::to_string(value) + ")");
}

void requireTarget(double stiffness, double target, const std::string& what) {
    if (stiffness > 0 && !(target > 0 && std::isfinite(target)))
        throw OpenMMException("MembraneForce: " + what + " must be positive (got " + std::to_string(target) + ")");
}

/** The largest membrane index (a million membranes per force; a larger index is a mistake or damaged input). */
const int MAX_MEMBRANE = 1 << 20;

void requireMembrane(int membrane) {
    if (membrane < 0)
        throw OpenMMException("MembraneForce: membrane index " + std::to_string(membrane) + " is negative");
    if (membrane > MAX_MEMBRANE)
        throw OpenMMException("MembraneForce: membrane index " + std::to_string(membrane) + " is above " +
                              std::to_string(MAX_MEMBRANE));
}

} // namespace

MembraneForce::MembraneForce()
    : kappa(0), tetherEnergy(0), lmin(0.67), lc1(0.85), lc0(1.15), lmax(1.33), tetherB(1.0) {}

int MembraneForce::getNumMembranes() const {
    int n = (int) membranes.size();
    for (const auto& t : triangles)
        n = std::max(n, t.membrane + 1);
    return n;
}

int MembraneForce::getNumTriangles() const {
    return (int) triangles.size();
}

int MembraneForce::addTriangle(int p1, int p2, int p3, int membrane) {
    triangles.push_back({0, 0, 0, 0});
    try {
        setTriangleParameters((int) triangles.size() - 1, p1, p2, p3, membrane);
    } catch (...) {
        triangles.pop_back();
        throw;
    }
    return (int) triangles.size() - 1;
}

void MembraneForce::getTriangleParameters(int index, int& p1, int& p2, int& p3, int& membrane) const {
    if (index < 0 || index >= (int) triangles.size())
        throw OpenMMException("MembraneForce: triangle index " + std::to_string(index) + " out of range");
    const TriangleInfo& t = triangles[index];
    p1 = t.p1;
    p2 = t.p2;
    p3 = t.p3;
    membrane = t.membrane;
}

void MembraneForce::setTriangleParameters(int index, int p1, int p2, int p3, int membrane) {
    if (index < 0 || index >= (int) triangles.size())
        throw OpenMMException("MembraneForce: triangle index " + std::to_string(index) + " out of range");
    if (p1 < 0 || p2 < 0 || p3 < 0)
        throw OpenMMException("MembraneForce: triangle " + std::to_string(index) + " has a negative particle index");
    if (p1 == p2 || p2 == p3 || p1 == p3)
        throw OpenMMException("MembraneForce: triangle " + std::to_string(index) + " repeats a particle index (" +
                              std::to_string(p1) + ", " + std::to_string(p2) + ", " + std::to_string(p3) + ")");
    requireMembrane(membrane);
    triangles[index] = {p1, p2, p3, membrane};
}

double MembraneForce::getBendingRigidity() const {
    return kappa;
}

void MembraneForce::setBendingRigidity(double value) {
    requireNonNegative(value, "the bending rigidity kappa");
    kappa = value;
}

void MembraneForce::setTetherParameters(double energy, double lmin_, double lc1_, double lc0_, double lmax_, double b) {
    requireNonNegative(energy, "the tether energy");
    if (!(lmin_ > 0 && lmin_ < lc1_ && lc1_ <= lc0_ && lc0_ < lmax_ && std::isfinite(lmax_)))
        throw OpenMMException("MembraneForce: tether lengths must satisfy 0 < lmin < lc1 <= lc0 < lmax");
    if (!(b > 0 && std::isfinite(b)))
        throw OpenMMException("MembraneForce: the tether length b must be positive");
    tetherEnergy = energy;
    lmin = lmin_;
    lc1 = lc1_;
    lc0 = lc0_;
    lmax = lmax_;
    tetherB = b;
}

void MembraneForce::getTetherParameters(double& energy, double& lmin_, double& lc1_, double& lc0_, double& lmax_,
                                        double& b) const {
    energy = tetherEnergy;
    lmin_ = lmin;
    lc1_ = lc1;
    lc0_ = lc0;
    lmax_ = lmax;
    b = tetherB;
}

MembraneForce::MembraneParameters& MembraneForce::membraneParameters(int membrane) {
    requireMembrane(membrane);
    if (membrane >= (int) membranes.size())
        membranes.resize(membrane + 1);
    return membranes[membrane];
}

void MembraneForce::setAreaConstraint(double kA, double A0, int membrane) {
    requireNonNegative(kA, "the area stiffness kA");
    requireTarget(kA, A0, "the target area A0");
    MembraneParameters& p = membraneParameters(membrane);
    p.areaStiffness = kA;
    p.targetArea = A0;
}

void MembraneForce::getAreaConstraint(int membrane, double& kA, double& A0) const {
    requireMembrane(membrane);
    const MembraneParameters p = membrane < (int) membranes.size() ? membranes[membrane] : MembraneParameters();
    kA = p.areaStiffness;
    A0 = p.targetArea;
}

void MembraneForce::setVolumeConstraint(double kV, double V0, int membrane) {
    requireNonNegative(kV, "the volume stiffness kV");
    requireTarget(kV, V0, "the target volume V0");
    MembraneParameters& p = membraneParameters(membrane);
    p.volumeStiffness = kV;
    p.targetVolume = V0;
}

void MembraneForce::getVolumeConstraint(int membrane, double& kV, double& V0) const {
    requireMembrane(membrane);
    const MembraneParameters p = membrane < (int) membranes.size() ? membranes[membrane] : MembraneParameters();
    kV = p.volumeStiffness;
    V0 = p.targetVolume;
}

void MembraneForce::setBondFlips(double kT, double attemptsPerBond, int interval) {
    if (!(kT > 0 && std::isfinite(kT)))
        throw OpenMMException("MembraneForce: the bond flip kT must be positive");
    requireNonNegative(attemptsPerBond, "the bond flip attempts per bond");
    if (interval < 1)
        throw OpenMMException("MembraneForce: the bond flip interval must be at least 1 step");
    flipKT = kT;
    flipAttemptsPerBond = attemptsPerBond;
    flipInterval = interval;
}

void MembraneForce::getBondFlips(double& kT, double& attemptsPerBond, int& interval) const {
    kT = flipKT;
    attemptsPerBond = flipAttemptsPerBond;
    interval = flipInterval;
}

int MembraneForce::attemptBondFlips(OpenMM::Context& context, int attempts) {
    if (attempts < 0)
        throw OpenMMException("MembraneForce: the number of flip attempts must be non-negative");
    return dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).flipBonds(getContextImpl(context), attempts);
}

void MembraneForce::getBondFlipStatistics(OpenMM::Context& context, long long& attempted, long long& accepted) {
    dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).getFlipStatistics(attempted, accepted);
}

OpenMM::ForceImpl* MembraneForce::createImpl() const {
    return new MembraneForceImpl(*this);
}

void MembraneForce::updateParametersInContext(OpenMM::Context& context) {
    dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).updateParametersInContext(getContextImpl(context));
}

MembraneMeasurements MembraneForce::getMeasurements(OpenMM::Context& context, int membrane) {
    std::vector<MembraneMeasurements> all =
        dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).getMeasurements(getContextImpl(context));
    if (membrane < 0 || membrane >= (int) all.size())
        throw OpenMMException("MembraneForce: membrane index " + std::to_string(membrane) + " out of range");
    return all[membrane];
}

std::vector<int> MembraneForce::getTrianglesInContext(OpenMM::Context& context) {
    return dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).getTriangles();
}

void MembraneForce::setTrianglesInContext(OpenMM::Context& context, const std::vector<int>& corners) {
    dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).setTriangles(getContextImpl(context), corners);
}

std::string MembraneForce::createCheckpoint(OpenMM::Context& context) {
    return dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).createCheckpoint();
}

void MembraneForce::loadCheckpoint(OpenMM::Context& context, const std::string& checkpointData) {
    dynamic_cast<MembraneForceImpl&>(getImplInContext(context)).loadCheckpoint(getContextImpl(context), checkpointData);
}
