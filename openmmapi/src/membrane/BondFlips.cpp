/*
 * Monte Carlo bond flips (docs/model.md section 1): the bond ij shared by triangles (i, j, k) and (j, i, l) is
 * replaced by kl with probability min[1, exp(-dE/kT)], dE the change of the whole membrane energy (tethers,
 * repulsion, bending, constraints), computed locally; flips that would leave a degree outside 3..9, join two
 * vertices already bonded, make a bond of l_max or more, or that the veto forbids (a solvent particle in the
 * tetrahedron the flip sweeps: MembraneCoupling) are refused. Below the move: the schedule and the random state
 * and counters (internal/BondFlips.h).
 */
#include "internal/MembraneCalculator.h"
#include "internal/CheckpointIO.h"
#include "internal/TetherPotentials.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <cmath>
#include <limits>
#include <istream>
#include <ostream>
#include <sstream>

using namespace VesiclePlugin;
using OpenMM::OpenMMException;
using OpenMM::Vec3;
using namespace VesiclePlugin::tether;

int MembraneCalculator::flipBonds(const std::vector<Vec3>& positions, int attempts, double kT, std::mt19937_64& rng,
                                  FlipVeto* veto) {
    const int ne = mesh.numEdges();
    if (attempts <= 0 || ne == 0)
        return 0;
    gatherPositions(positions);
    if (veto != nullptr)
        veto->beginFlips(positions);
    triangleStage(0, mesh.numTriangles());
    finishTotals();
    std::vector<double> area(membraneArea), volume(membraneVolume);
    std::vector<std::vector<int>> around(mesh.numVertices());
    for (int t = 0; t < mesh.numTriangles(); t++)
        for (int k = 0; k < 3; k++)
            around[mesh.triangles[3 * t + k]].push_back(t);
    // Each vertex's bending energy for the current triangulation (updated as flips are accepted).
    std::vector<double> bending(mesh.numVertices());
    for (int v = 0; v < mesh.numVertices(); v++)
        bending[v] = vertexBending(v, around);
    auto constraintEnergy = [&](int m, double A, double V) {
        const auto& mp = params.membranes[m];
        double u = 0;
        if (mp.areaStiffness > 0)
            u += 0.5 * mp.areaStiffness * (A - mp.targetArea) * (A - mp.targetArea) / mp.targetArea;
        if (mp.volumeStiffness > 0)
            u += 0.5 * mp.volumeStiffness * (V - mp.targetVolume) * (V - mp.targetVolume) / mp.targetVolume;
        return u;
    };
    auto tether = [&](int a, int b) {
        if (params.tetherEnergy == 0)
            return 0.0;
        const Vec3 d = pos[a] - pos[b];
        const double r = std::sqrt(d.dot(d));
        if (r <= params.lc0)
            return 0.0;
        if (r >= params.lmax)
            return INF;
        double dUdr;
        return tetherAttraction(r, params, dUdr);
    };
    auto remove = [](std::vector<int>& list, int x) {
        for (size_t n = 0; n < list.size(); n++)
            if (list[n] == x) {
                list[n] = list.back();
                list.pop_back();
                return;
            }
    };
    std::uniform_int_distribution<int> pickEdge(0, ne - 1);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    int accepted = 0;
    for (int attempt = 0; attempt < attempts; attempt++) {
        const int e = pickEdge(rng);
        const double u = uniform(rng); // drawn for every attempt, so the stream does not depend on rejections
        const int i = mesh.edges[2 * e], j = mesh.edges[2 * e + 1];
        // The triangles t1 = (i, j, k) and t2 = (j, i, l), i.e. the ones running i->j and j->i.
        int t1 = -1, t2 = -1, k = -1, l = -1;
        for (int t : around[i]) {
            const int* c = &mesh.triangles[3 * t];
            for (int q = 0; q < 3; q++) {
                if (c[q] == i && c[(q + 1) % 3] == j) {
                    t1 = t;
                    k = c[(q + 2) % 3];
                }
                if (c[q] == j && c[(q + 1) % 3] == i) {
                    t2 = t;
                    l = c[(q + 2) % 3];
                }
            }
        }
        if (t1 < 0 || t2 < 0 || k == l)
            continue;
        if (around[i].size() <= 3 || around[j].size() <= 3 || around[k].size() >= 9 || around[l].size() >= 9)
            continue;
        bool bonded = false;
        for (int t : around[k]) {
            const int* c = &mesh.triangles[3 * t];
            if (c[0] == l || c[1] == l || c[2] == l)
                bonded = true;
        }
        if (bonded)
            continue;
        const Vec3 dkl = pos[k] - pos[l];
        if (dkl.dot(dkl) >= params.lmax * params.lmax)
            continue;
        const int m = mesh.triangleMembrane[t1];
        int* c1 = &mesh.triangles[3 * t1];
        int* c2 = &mesh.triangles[3 * t2];
        double a1, v1, a2, v2;
        triangleAreaVolume(c1, a1, v1);
        triangleAreaVolume(c2, a2, v2);
        const double before = bending[i] + bending[j] + bending[k] + bending[l] + tether(i, j) +
                              constraintEnergy(m, area[m], volume[m]);
        // Flip: (i, j, k), (j, i, l) -> (k, i, l), (l, j, k); i leaves t2, j leaves t1, k joins t2, l joins t1.
        const int old1[3] = {c1[0], c1[1], c1[2]}, old2[3] = {c2[0], c2[1], c2[2]};
        c1[0] = k, c1[1] = i, c1[2] = l;
        c2[0] = l, c2[1] = j, c2[2] = k;
        remove(around[i], t2);
        remove(around[j], t1);
        around[k].push_back(t2);
        around[l].push_back(t1);
        double b1, w1, b2, w2;
        triangleAreaVolume(c1, b1, w1);
        triangleAreaVolume(c2, b2, w2);
        const double newArea = area[m] - a1 - a2 + b1 + b2, newVolume = volume[m] - v1 - v2 + w1 + w2;
        const double bi = vertexBending(i, around), bj = vertexBending(j, around), bk = vertexBending(k, around),
                     bl = vertexBending(l, around);
        const double after = bi + bj + bk + bl + tether(k, l) + constraintEnergy(m, newArea, newVolume);
        const double dU = after - before;
        // A flip that would turn the membrane inside out (volume <= 0) is never made: such a state is not a
        // membrane, and excluding it keeps the moves between the remaining states symmetric.
        if (newVolume > 0 && std::isfinite(dU) && (dU <= 0 || u < std::exp(-dU / kT)) &&
            (veto == nullptr || !veto->forbids({mesh.particles[i], mesh.particles[j], mesh.particles[k], mesh.particles[l]},
                                               pos[i], pos[j], pos[k], pos[l]))) {
            area[m] = newArea;
            volume[m] = newVolume;
            bending[i] = bi, bending[j] = bj, bending[k] = bk, bending[l] = bl;
            mesh.edges[2 * e] = std::min(k, l);
            mesh.edges[2 * e + 1] = std::max(k, l);
            accepted++;
        }
        else {
            for (int q = 0; q < 3; q++) {
                c1[q] = old1[q];
                c2[q] = old2[q];
            }
            remove(around[k], t2);
            remove(around[l], t1);
            around[i].push_back(t2);
            around[j].push_back(t1);
        }
    }
    if (accepted > 0) {
        // Rebuild the indexes (and check the surface is still a closed, oriented manifold).
        std::vector<int> local(mesh.triangles);
        mesh.index(local);
    }
    return accepted;
}

// ---------------------------------------------------------------------------------------------------------------
// The schedule, the random state and the counters (BondFlips.h)

int VesiclePlugin::bondFlipAttemptsDue(const MembraneForce& force, long long stepCount) {
    double kT, attemptsPerBond;
    int interval;
    force.getBondFlips(kT, attemptsPerBond, interval);
    if (attemptsPerBond <= 0 || stepCount % interval != 0)
        return 0;
    // The number of bonds of a closed triangulation is 3/2 its number of triangles.
    return (int) std::lround(attemptsPerBond * 1.5 * force.getNumTriangles());
}

void BondFlipState::initialize(const MembraneForce& force) {
    int seed = force.getBondFlipSeed();
    if (seed == 0)
        seed = (int) (std::random_device()() & 0x7fffffff) | 1;
    random.seed((uint64_t) seed);
    setParameters(force);
}

void BondFlipState::setParameters(const MembraneForce& force) {
    double attemptsPerBond;
    int interval;
    force.getBondFlips(kT, attemptsPerBond, interval);
}

int BondFlipState::flip(MembraneCalculator& calculator, const std::vector<Vec3>& positions, int attempts,
                        FlipVeto* veto) {
    if (!(kT > 0))
        throw OpenMMException("MembraneForce: set the bond flip kT with setBondFlips() first");
    const int accepted = calculator.flipBonds(positions, attempts, kT, random, veto);
    attemptedCount += attempts;
    acceptedCount += accepted;
    return accepted;
}

void BondFlipState::write(std::ostream& stream) const {
    stream.write(reinterpret_cast<const char*>(&attemptedCount), sizeof(attemptedCount));
    stream.write(reinterpret_cast<const char*>(&acceptedCount), sizeof(acceptedCount));
    stream << random << ' ';
}

void BondFlipState::read(std::istream& stream) {
    long long attempted, accepted;
    checkpoint::read(stream, attempted, "MembraneForce");
    checkpoint::read(stream, accepted, "MembraneForce");
    std::mt19937_64 state;
    stream >> state;
    stream.get();
    if (!stream)
        throw OpenMMException("MembraneForce: the checkpoint is truncated or corrupted (the flips' random state)");
    if (attempted < 0 || accepted < 0 || accepted > attempted)
        throw OpenMMException("MembraneForce: the checkpoint is corrupted (flip counts " + std::to_string(accepted) +
                              " of " + std::to_string(attempted) + ")");
    attemptedCount = attempted;
    acceptedCount = accepted;
    random = state;
}
