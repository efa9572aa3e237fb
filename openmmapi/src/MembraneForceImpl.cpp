#include "internal/MembraneForceImpl.h"
#include "openmm/internal/ContextImpl.h"
#include <algorithm>
#include <cmath>
#include <set>

using namespace VesiclePlugin;
using namespace OpenMM;

void MembraneForceImpl::initialize(ContextImpl& context) {
    kernel = context.getPlatform().createKernel(CalcMembraneForceKernel::Name(), context);
    // The kernel checks the triangulation (closed, oriented manifold; indices in range) and the parameters.
    kernel.getAs<CalcMembraneForceKernel>().initialize(context.getSystem(), owner);
}

double MembraneForceImpl::calcForcesAndEnergy(ContextImpl& context, bool includeForces, bool includeEnergy, int groups) {
    if ((groups & (1 << owner.getForceGroup())) != 0)
        return kernel.getAs<CalcMembraneForceKernel>().execute(context, includeForces, includeEnergy);
    return 0.0;
}

double MembraneForceImpl::computeTethers(ContextImpl& context, std::vector<Vec3>& forces, std::string* failure) {
    return kernel.getAs<CalcMembraneForceKernel>().computeTethers(context, forces, failure);
}

void MembraneForceImpl::selectSteepTethers(ContextImpl& context, double margin, std::vector<int>& particles) {
    kernel.getAs<CalcMembraneForceKernel>().selectSteepTethers(context, margin, particles);
}

double MembraneForceImpl::computeSteepTethers(ContextImpl& context, std::vector<Vec3>& forces, std::string* failure,
                                              int cluster) {
    return kernel.getAs<CalcMembraneForceKernel>().computeSteepTethers(context, forces, failure, cluster);
}

int MembraneForceImpl::getNumSteepClusters(ContextImpl& context) {
    return kernel.getAs<CalcMembraneForceKernel>().getNumSteepClusters(context);
}

void MembraneForceImpl::getSteepCluster(ContextImpl& context, int cluster, std::vector<int>& particles) {
    kernel.getAs<CalcMembraneForceKernel>().getSteepCluster(context, cluster, particles);
}

double MembraneForceImpl::computeSmooth(ContextImpl& context, std::vector<Vec3>& forces) {
    return kernel.getAs<CalcMembraneForceKernel>().computeSmooth(context, forces);
}

std::vector<std::pair<int, int>> MembraneForceImpl::getBondedParticles() const {
    std::set<std::pair<int, int>> bonds;
    for (int t = 0; t < owner.getNumTriangles(); t++) {
        int p[3], membrane;
        owner.getTriangleParameters(t, p[0], p[1], p[2], membrane);
        for (int k = 0; k < 3; k++)
            bonds.insert({std::min(p[k], p[(k + 1) % 3]), std::max(p[k], p[(k + 1) % 3])});
    }
    return std::vector<std::pair<int, int>>(bonds.begin(), bonds.end());
}

void MembraneForceImpl::updateParametersInContext(ContextImpl& context) {
    kernel.getAs<CalcMembraneForceKernel>().copyParametersToContext(context, owner);
    context.systemChanged();
}

std::vector<MembraneMeasurements> MembraneForceImpl::getMeasurements(ContextImpl& context) {
    return kernel.getAs<CalcMembraneForceKernel>().getMeasurements(context);
}

std::vector<int> MembraneForceImpl::getTriangles() const {
    return kernel.getAs<const CalcMembraneForceKernel>().getTriangles();
}

void MembraneForceImpl::setTriangles(const std::vector<int>& triangles) {
    kernel.getAs<CalcMembraneForceKernel>().setTriangles(triangles);
}

void MembraneForceImpl::updateContextState(ContextImpl& context, bool& forcesInvalid) {
    double kT, attemptsPerBond;
    int interval;
    owner.getBondFlips(kT, attemptsPerBond, interval);
    if (attemptsPerBond <= 0 || context.getStepCount() % interval != 0)
        return;
    // The number of bonds of a closed triangulation is 3/2 its number of triangles.
    const int attempts = (int) std::lround(attemptsPerBond * 1.5 * owner.getNumTriangles());
    if (kernel.getAs<CalcMembraneForceKernel>().flipBonds(context, attempts) > 0)
        forcesInvalid = true;
}

int MembraneForceImpl::flipBonds(ContextImpl& context, int attempts) {
    return kernel.getAs<CalcMembraneForceKernel>().flipBonds(context, attempts);
}

void MembraneForceImpl::getFlipStatistics(long long& attempted, long long& accepted) const {
    kernel.getAs<const CalcMembraneForceKernel>().getFlipStatistics(attempted, accepted);
}

void MembraneForceImpl::writeState(std::ostream& stream) const {
    kernel.getAs<const CalcMembraneForceKernel>().writeState(stream);
}

void MembraneForceImpl::readState(std::istream& stream) {
    kernel.getAs<CalcMembraneForceKernel>().readState(stream);
}

void MembraneForceImpl::writeAll(const ContextImpl& context, std::ostream& stream) {
    for (const ForceImpl* impl : context.getForceImpls())
        if (const MembraneForceImpl* membrane = dynamic_cast<const MembraneForceImpl*>(impl))
            membrane->writeState(stream);
}

void MembraneForceImpl::readAll(ContextImpl& context, std::istream& stream) {
    for (ForceImpl* impl : context.getForceImpls())
        if (MembraneForceImpl* membrane = dynamic_cast<MembraneForceImpl*>(impl))
            membrane->readState(stream);
}

void MembraneForceImpl::setFlipVeto(FlipVeto* veto) {
    kernel.getAs<CalcMembraneForceKernel>().setFlipVeto(veto);
}
