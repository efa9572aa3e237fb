#include "internal/MembraneCoupling.h"
#include "internal/CheckpointIO.h"
#include "internal/mpcd/Streaming.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <iterator>
#include <cmath>
#include <istream>
#include <ostream>
#include <type_traits>

using namespace VesiclePlugin;
using OpenMM::Vec3;

namespace {
const double ZERO_ACCELERATION[3] = {0.0, 0.0, 0.0};
// The most wall bounces followed in one particle's step (as in mpcd::stream).
constexpr int MAX_WALL_PASSES = 16;
// A contact record whose first corner is this marks a wall bounce (v -> -v) in a particle's sequence.
constexpr int WALL = -1;
// How far (nm) the vertices may move (plus the flips' tetrahedron heights) before the near particles are chosen
// again; the cells of the triangle grid, in collision cells.
constexpr double MARGIN = 0.5;
constexpr double GRID = 0.5;
constexpr int SELECTION_DILATION = 3;
// The largest clearance computed (nm): a particle that far from the surface waits until its path plus the
// membrane's motion could cover it (most do for the whole interval); looking farther costs more than it saves.
constexpr double CLEARANCE_CAP = 0.5;
// Below this many near particles a step streams them on one thread: handing work to the thread pool costs more.
constexpr size_t MIN_NEAR_FOR_THREADS = 1000000;

} // namespace

void MembraneCoupling::beginInterval(MPCDSolvent& solvent, const std::vector<int>& newCorners,
                                     const std::vector<Vec3>& positions, bool isSheared, Executor& executor) {
    fluid = &solvent;
    // Without solvent there is nothing to bounce (and the membrane may then span the whole box).
    corners = solvent.numParticles() > 0 ? newCorners : std::vector<int>();
    sheared = isSheared;
    near.clear();
    nearActive.clear();
    nearClearance.clear();
    nearPathSpeed.clear();
    numLazy = 0;
    nearTime = solvent.streamedTime();
    select(solvent, positions, nearTime, executor);
}

void MembraneCoupling::select(MPCDSolvent& solvent, const std::vector<Vec3>& positions, double elapsed,
                              Executor& executor) {
    generation++;
    flipHeight = 0;
    reference = positions;
    displacement = 0;
    // Keep the particles that stream with the MD steps already; all others are chosen again.
    std::vector<int> kept;
    std::vector<char> isActive(solvent.numParticles(), 0);
    for (size_t n = 0; n < near.size(); n++)
        if (nearActive[n]) {
            isActive[near[n]] = 1;
            kept.push_back(near[n]);
        }
    // Bring the others to the present: they stream freely (the membrane was out of their reach so far).
    if (elapsed > solvent.streamedTime())
        solvent.streamFree(elapsed, kept, executor);
    near = kept;
    nearActive.assign(near.size(), 1);
    nearClearance.assign(near.size(), 0);
    nearPathSpeed.assign(near.size(), 0);
    numLazy = 0;
    nearTime = elapsed;
    const mpcd::Box& box = solvent.getBox();
    // The grid of the triangles where they are now; paths up to SELECTION_DILATION cells long (the margin for the
    // membrane's motion plus the particle's own path) are tested in one look-up.
    surface.setSurface(corners, positions, positions, 1.0, Vec3(box.L[0], box.L[1], box.L[2]), GRID * solvent.cellSize(),
                       sheared, SELECTION_DILATION);
    if (corners.empty()) {
        rebuildLists();
        return;
    }
    const double* acceleration = solvent.acceleration();
    const double g = acceleration == nullptr ? 0.0 : std::sqrt(acceleration[0] * acceleration[0] +
                                                               acceleration[1] * acceleration[1] +
                                                               acceleration[2] * acceleration[2]);
    const double remaining = solvent.collisionTime() - elapsed;
    mpcd::ParticleArrays p = solvent.particles();
    // Each thread takes a range of the particles; their lists are joined in the particles' order.
    const int numThreads = executor.numThreads();
    if ((int) work.size() < numThreads)
        work.resize(numThreads);
    executor.run([&](int k) {
        Work& w = work[k];
        w.candidates.clear();
        w.clearances.clear();
        w.speeds.clear();
        int begin, end;
        Executor::splitRange(p.count, numThreads, k, begin, end);
        for (int i = begin; i < end; i++) {
            if (isActive[i])
                continue;
            const double r[3] = {p.x[i], p.y[i], p.z[i]};
            const double speed = std::sqrt(p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]);
            // Walls and bounces only turn a particle around: its path over the rest of the interval is at most
            // (|v| + g t) t long; the membrane may move by the margin before they are chosen again.
            const double pathSpeed = speed + g * remaining;
            if (!surface.mayHit(r, pathSpeed * remaining + MARGIN))
                continue;
            // It waits with the others (lazy) for as long as its path plus the membrane's motion cannot reach
            // across the clearance it has now.
            w.candidates.push_back(i);
            w.clearances.push_back(surface.clearance(r, CLEARANCE_CAP, w.scratch));
            w.speeds.push_back(pathSpeed);
        }
    });
    for (int k = 0; k < numThreads; k++) {
        const Work& w = work[k];
        near.insert(near.end(), w.candidates.begin(), w.candidates.end());
        nearClearance.insert(nearClearance.end(), w.clearances.begin(), w.clearances.end());
        nearPathSpeed.insert(nearPathSpeed.end(), w.speeds.begin(), w.speeds.end());
        numLazy += (long long) w.candidates.size();
    }
    nearActive.resize(near.size(), 0);
    rebuildLists();
}

void MembraneCoupling::activate(MPCDSolvent& solvent, size_t n, double t) {
    if (nearActive[n])
        return;
    if (t > solvent.streamedTime())
        solvent.streamParticle(near[n], t);
    nearActive[n] = 1;
    numLazy--;
    listsStale = true;
}

void MembraneCoupling::rebuildLists() {
    activeNear.clear();
    lazyList.clear();
    for (size_t n = 0; n < near.size(); n++)
        (nearActive[n] ? activeNear : lazyList).push_back((int) n);
    numLazy = (long long) lazyList.size();
    listsStale = false;
}

const std::vector<int>& MembraneCoupling::streamed() {
    activeList.clear();
    for (size_t n = 0; n < near.size(); n++)
        if (nearActive[n])
            activeList.push_back(near[n]);
    return activeList;
}

void MembraneCoupling::streamStep(MPCDSolvent& solvent, const std::vector<Vec3>& start, const std::vector<Vec3>& end,
                                  double dt, double tEnd, std::vector<Vec3>& velocities,
                                  const std::vector<double>& masses, Executor& executor) {
    if (corners.empty() || solvent.numParticles() == 0)
        return;
    fluid = &solvent;
    // Every particle that can meet the membrane in this step is near while no vertex has moved farther than the
    // margin (less the flips' tetrahedron heights) since they were chosen; over the step the vertices move on
    // straight lines, so no farther than at its start or its end.
    double largest = 0;
    for (int p : corners) {
        const Vec3 d = end[p] - reference[p];
        largest = std::max(largest, d.dot(d));
    }
    displacement = std::max(displacement, std::sqrt(largest));
    if (displacement + flipHeight >= MARGIN) {
        select(solvent, start, tEnd - dt, executor);
        largest = 0;
        for (int p : corners) {
            const Vec3 d = end[p] - start[p];
            largest = std::max(largest, d.dot(d));
        }
        displacement = std::sqrt(largest);
    }
    const mpcd::Box& box = solvent.getBox();
    surface.setSurface(corners, start, end, dt, Vec3(box.L[0], box.L[1], box.L[2]), GRID * solvent.cellSize(), sheared, 0);
    generation++;
    mpcd::ParticleArrays p = solvent.particles();
    const double* g = solvent.acceleration();
    const double tStart = tEnd - dt, bulkTime = solvent.streamedTime(), motion = displacement;
    // 1. The waiting particles whose path plus the membrane's motion could now cover their clearance join: they
    //    stream freely to the step's start. The active ones are kept in the particles' order.
    if (listsStale)
        rebuildLists();
    const double reachTime = tEnd - bulkTime;
    size_t kept = 0;
    joined.clear();
    for (int n : lazyList) {
        if (nearPathSpeed[n] * reachTime + motion < nearClearance[n]) {
            lazyList[kept++] = n;
            continue;
        }
        if (tStart > bulkTime)
            solvent.streamParticle(near[n], tStart);
        nearActive[n] = 1;
        joined.push_back(n);
    }
    lazyList.resize(kept);
    numLazy = (long long) kept;
    if (!joined.empty()) {
        merged.resize(activeNear.size() + joined.size());
        std::merge(activeNear.begin(), activeNear.end(), joined.begin(), joined.end(), merged.begin());
        activeNear.swap(merged);
    }
    Executor serial;
    Executor& run = activeNear.size() >= MIN_NEAR_FOR_THREADS ? executor : serial;
    const int numThreads = run.numThreads();
    if ((int) work.size() < numThreads)
        work.resize(numThreads);
    // 2. The paths, each thread a range of the active particles: reflected at the triangles and the walls, the
    //    contacts recorded in the particles' order. Velocities stay those before the step (with the kick).
    solvent.withGeometry([&](const auto& geometry) {
        using G = std::decay_t<decltype(geometry)>;
        run.run([&](int k) {
            Work& w = work[k];
            w.contacts.clear();
            w.contactParticle.clear();
            int begin, stop;
            Executor::splitRange((int) activeNear.size(), numThreads, k, begin, stop);
            for (int a = begin; a < stop; a++) {
                const int i = near[activeNear[a]];
                double r[3] = {p.x[i], p.y[i], p.z[i]}, v[3] = {p.vx[i], p.vy[i], p.vz[i]};
                // The body force as a kick at the step's start: the path within the step is then straight, as the
                // contact test with the moving triangles assumes.
                if (g != nullptr)
                    for (int d = 0; d < 3; d++)
                        v[d] += g[d] * dt;
                p.vx[i] = v[0], p.vy[i] = v[1], p.vz[i] = v[2];
                double t = 0;
                for (int pass = 0; pass < MAX_WALL_PASSES; pass++) {
                    surface.bounce(r, v, t, w.scratch, w.contacts);
                    w.contactParticle.resize(w.contacts.size(), i);
                    const double left = geometry.detectCollision(r, v, dt - t, ZERO_ACCELERATION);
                    if (!(left > 0))
                        break;
                    w.contacts.push_back(MembraneBounce::Contact{{WALL, WALL, WALL}, {0, 0, 0}});
                    w.contactParticle.push_back(i);
                    t = dt - left;
                }
                if (G::hasWalls && geometry.isOutside(r))
                    geometry.clampInside(r);
                p.x[i] = r[0], p.y[i] = r[1], p.z[i] = r[2];
            }
        });
    });
    // 3. The collisions, one after another in the particles' order, with the vertices' present velocities.
    const double mass = solvent.particleMass();
    for (int k = 0; k < numThreads; k++) {
        const Work& w = work[k];
        for (size_t c = 0; c < w.contacts.size(); c++) {
            const int i = w.contactParticle[c];
            const MembraneBounce::Contact& contact = w.contacts[c];
            Vec3 u(p.vx[i], p.vy[i], p.vz[i]);
            if (contact.corners[0] == WALL)
                u = -u;
            else {
                bounces++;
                Vec3 wall;
                double inverseM = 0;
                for (int q = 0; q < 3; q++) {
                    const int vertex = contact.corners[q];
                    wall += velocities[vertex] * contact.weights[q];
                    if (masses[vertex] > 0)
                        inverseM += contact.weights[q] * contact.weights[q] / masses[vertex];
                }
                const double mu = mass / (1 + mass * inverseM);
                const Vec3 J = (u - wall) * (-2 * mu);
                u += J / mass;
                for (int q = 0; q < 3; q++) {
                    const int vertex = contact.corners[q];
                    if (masses[vertex] > 0)
                        velocities[vertex] -= J * (contact.weights[q] / masses[vertex]);
                }
            }
            p.vx[i] = u[0], p.vy[i] = u[1], p.vz[i] = u[2];
        }
    }
    // 4. Into the box (Lees–Edwards at tEnd).
    const mpcd::LeesEdwards& le = solvent.leesEdwards();
    const double offset = le.offset(box, solvent.intervalStart() + tEnd), jump = le.velocityJump(box);
    for (int n : activeNear) {
        const int i = near[n];
        mpcd::wrapParticle(box, offset, jump, p.x[i], p.y[i], p.z[i], p.vx[i]);
    }
    nearTime = tEnd;
}

void MembraneCoupling::writeCheckpoint(std::ostream& out) const {
    checkpoint::writeVector(out, corners);
    checkpoint::write(out, (char) sheared);
    checkpoint::writeVector(out, near);
    checkpoint::writeVector(out, nearActive);
    checkpoint::writeVector(out, nearClearance);
    checkpoint::writeVector(out, nearPathSpeed);
    checkpoint::write(out, nearTime);
    checkpoint::writeVector(out, reference);
    checkpoint::write(out, displacement);
    checkpoint::write(out, flipHeight);
    checkpoint::write(out, bounces);
}

void MembraneCoupling::readCheckpoint(std::istream& in, int numSystemParticles) {
    if (fluid == nullptr)
        throw OpenMM::OpenMMException("MPCDIntegrator: internal error (coupling without solvent)");
    const int64_t numSolvent = fluid->numParticles();
    checkpoint::readVector(in, corners, 3 * (int64_t) numSystemParticles * 3);
    for (int c : corners)
        if (c < 0 || c >= numSystemParticles)
            throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (triangle corners)");
    char s;
    checkpoint::read(in, s);
    sheared = s != 0;
    checkpoint::readVector(in, near, numSolvent);
    for (int i : near)
        if (i < 0 || i >= numSolvent)
            throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent)");
    checkpoint::readVector(in, nearActive, numSolvent);
    checkpoint::readVector(in, nearClearance, numSolvent);
    checkpoint::readVector(in, nearPathSpeed, numSolvent);
    if (nearActive.size() != near.size() || nearClearance.size() != near.size() || nearPathSpeed.size() != near.size())
        throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent)");
    checkpoint::read(in, nearTime);
    checkpoint::readVector(in, reference, numSystemParticles);
    checkpoint::read(in, displacement);
    checkpoint::read(in, flipHeight);
    checkpoint::read(in, bounces);
    if (!(nearTime >= 0 && nearTime <= fluid->collisionTime()) || (!reference.empty() && (int) reference.size() != numSystemParticles))
        throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent)");
    const double limit = fluid->speedLimit();
    for (size_t q = 0; q < near.size(); q++)
        if (!(nearPathSpeed[q] >= 0 && nearPathSpeed[q] <= 2 * limit) || std::isnan(nearClearance[q]))
            throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent speeds)");
    if (!(displacement >= 0 && std::isfinite(displacement)) || !(flipHeight >= 0 && std::isfinite(flipHeight)))
        throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent margins)");
    for (const Vec3& r : reference)
        if (!(std::isfinite(r[0]) && std::isfinite(r[1]) && std::isfinite(r[2])))
            throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt (vertex reference positions)");
    rebuildLists();
    generation++;
}

FlipVeto& MembraneCoupling::flipVeto(MPCDSolvent& solvent) {
    fluid = &solvent;
    veto.coupling = this;
    veto.binnedGeneration = -1;
    return veto;
}

void MembraneCoupling::Veto::bin() {
    MembraneCoupling& c = *coupling;
    if (binnedGeneration == c.generation)
        return;
    const mpcd::Box& box = c.fluid->getBox();
    const double a = c.fluid->cellSize();
    for (int d = 0; d < 3; d++)
        n[d] = (int) std::lround(box.L[d] / a);
    auto cellOf = [&](double x, int d) {
        int k = (int) std::floor(x / a) % n[d];
        return k < 0 ? k + n[d] : k;
    };
    mpcd::ParticleArrays p = c.fluid->particles();
    cellStart.assign(n[0] * n[1] * n[2] + 1, 0);
    std::vector<int> cell(c.near.size());
    for (size_t q = 0; q < c.near.size(); q++) {
        const int i = c.near[q];
        cell[q] = (cellOf(p.z[i], 2) * n[1] + cellOf(p.y[i], 1)) * n[0] + cellOf(p.x[i], 0);
        cellStart[cell[q] + 1]++;
    }
    for (size_t k = 1; k < cellStart.size(); k++)
        cellStart[k] += cellStart[k - 1];
    cellParticles.resize(c.near.size());
    std::vector<int> cursor(cellStart.begin(), cellStart.end() - 1);
    for (size_t q = 0; q < c.near.size(); q++)
        cellParticles[cursor[cell[q]]++] = (int) q; // the near entry
    binnedGeneration = c.generation;
}

template <class F>
bool MembraneCoupling::Veto::forNearby(const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l, double reach,
                                       F&& visit) {
    bin();
    MembraneCoupling& c = *coupling;
    const mpcd::Box& box = c.fluid->getBox();
    const double a = c.fluid->cellSize();
    mpcd::ParticleArrays p = c.fluid->particles();
    Vec3 lo = i, hi = i;
    for (const Vec3& x : {j, k, l})
        for (int d = 0; d < 3; d++) {
            lo[d] = std::min(lo[d], x[d]);
            hi[d] = std::max(hi[d], x[d]);
        }
    const Vec3 centre = (i + j + k + l) * 0.25;
    // The cells the flip's box touches, each periodic cell at most once (a flip spread wider than the box, or at
    // a far position, visits every cell once instead of overflowing or looping for ever).
    long long first[3], last[3];
    for (int d = 0; d < 3; d++) {
        const double f = std::floor((lo[d] - reach) / a), g = std::floor((hi[d] + reach) / a);
        if (g - f < n[d] && std::abs(f) < 1e15) {
            first[d] = (long long) f;
            last[d] = (long long) g;
        }
        else {
            first[d] = 0;
            last[d] = n[d] - 1;
        }
    }
    auto wrap = [&](long long c, int d) { return (int) (((c % n[d]) + n[d]) % n[d]); };
    for (long long z = first[2]; z <= last[2]; z++)
        for (long long y = first[1]; y <= last[1]; y++)
            for (long long x = first[0]; x <= last[0]; x++) {
                const int cell = (wrap(z, 2) * n[1] + wrap(y, 1)) * n[0] + wrap(x, 0);
                for (int s = cellStart[cell]; s < cellStart[cell + 1]; s++) {
                    const int q = cellParticles[s], particle = c.near[q];
                    Vec3 r(p.x[particle], p.y[particle], p.z[particle]);
                    for (int d = 0; d < 3; d++)
                        r[d] += box.L[d] * std::round((centre[d] - r[d]) * box.invL[d]); // image nearest the flip
                    if (visit(q, r))
                        return true;
                }
            }
    return false;
}

bool MembraneCoupling::Veto::forbids(const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l) {
    MembraneCoupling& c = *coupling;
    if (c.fluid == nullptr || c.near.empty())
        return false;
    // The waiting particles are where they were at the solvent's streamed time: bring them to the present.
    if (c.numLazy > 0 && c.nearTime > c.fluid->streamedTime()) {
        for (size_t n = 0; n < c.near.size(); n++)
            c.activate(*c.fluid, n, c.nearTime);
        c.generation++;
    }
    auto orient = [](const Vec3& a, const Vec3& b, const Vec3& e, const Vec3& d) { return (b - a).cross(e - a).dot(d - a); };
    const double volume = orient(i, j, k, l);
    const bool inside = forNearby(i, j, k, l, 0.0, [&](int, const Vec3& r) {
        // Inside the tetrahedron: on the same side of each face as the opposite vertex.
        const double s0 = orient(r, j, k, l), s1 = orient(i, r, k, l), s2 = orient(i, j, r, l), s3 = orient(i, j, k, r);
        return volume > 0 ? (s0 >= 0 && s1 >= 0 && s2 >= 0 && s3 >= 0) : (s0 <= 0 && s1 <= 0 && s2 <= 0 && s3 <= 0);
    });
    if (inside)
        return true;
    // Allowed. The new triangles lie in the tetrahedron: a waiting particle is now at least as far from the
    // surface as from the tetrahedron's bounding box.
    if (c.numLazy > 0) {
        Vec3 lo = i, hi = i;
        for (const Vec3& x : {j, k, l})
            for (int d = 0; d < 3; d++) {
                lo[d] = std::min(lo[d], x[d]);
                hi[d] = std::max(hi[d], x[d]);
            }
        forNearby(i, j, k, l, MARGIN, [&](int q, const Vec3& r) {
            if (!c.nearActive[q]) {
                double d2 = 0;
                for (int d = 0; d < 3; d++) {
                    const double out = std::max({lo[d] - r[d], r[d] - hi[d], 0.0});
                    d2 += out * out;
                }
                c.nearClearance[q] = std::min(c.nearClearance[q], std::sqrt(d2));
            }
            return false;
        });
    }
    // For the particles not chosen: the flip moves the surface from faces ijk, jil of the tetrahedron to faces
    // ikl, jlk, by at most its height, the distance between the lines ij and kl.
    const Vec3 normal = (j - i).cross(l - k);
    const double length = std::sqrt(normal.dot(normal));
    double height;
    if (length > 1e-12 * (j - i).dot(j - i))
        height = std::abs((k - i).dot(normal)) / length;
    else {
        const Vec3 u = (j - i) / std::sqrt((j - i).dot(j - i)), w = k - i;
        height = std::sqrt(std::max(0.0, w.dot(w) - w.dot(u) * w.dot(u)));
    }
    c.flipHeight = std::max(c.flipHeight, height);
    return false;
}
