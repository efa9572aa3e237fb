#include "internal/MembraneCoupling.h"
#include "internal/CheckpointIO.h"
#include "internal/mpcd/Streaming.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <iterator>
#include <cmath>
#include <istream>
#include <ostream>
#include <sstream>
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
// After a particle's step its clearance is looked for up to what its path and the membrane's motion could cover
// in the rest of the interval (the vertices' motion estimated from the snapshots, with this much to spare), at
// most STEP_CLEARANCE_CAP nm: a particle that far waits to the interval's end, and a smaller look-up is cheaper.
constexpr double STEP_CLEARANCE_SPARE = 1.25;
constexpr double STEP_CLEARANCE_CAP = 0.5;
// No near particle keeps a clearance above MARGIN: a flip changes the surface only inside its tetrahedron, and
// the veto lowers the clearances of the near particles within MARGIN of it (Veto::forbids); one farther away
// is then at least MARGIN from the new triangles, and so no nearer to them than its clearance claims.
static_assert(STEP_CLEARANCE_CAP <= MARGIN, "a clearance kept after a step must not exceed the flips' reach");
// A flip's bound on how far it moved the surface is refined (Veto: addFlipBound) only beyond this (nm) or the
// largest bound so far: below, the work costs more than the margin it would leave.
constexpr double FLIP_ENOUGH = 0.1;
// The most vertex snapshots kept (one per MD step since the near particles were chosen): beyond, they are chosen
// again, so that memory and the per-step update stay bounded however many MD steps a collision interval has.
constexpr size_t MAX_SNAPSHOTS = 64;
// Below this many near particles a step looks at them on one thread: handing work to the thread pool costs more.
constexpr int MIN_NEAR_FOR_THREADS = 4096;

} // namespace

void MembraneCoupling::beginInterval(MPCDSolvent& solvent, const std::vector<int>& newCorners,
                                     const std::vector<Vec3>& positions, bool isSheared, Executor& executor) {
    solvent_ = &solvent;
    // Without solvent there is nothing to bounce (and the membrane may then span the whole box).
    corners = solvent.numParticles() > 0 ? newCorners : std::vector<int>();
    sheared = isSheared;
    vertices = corners;
    std::sort(vertices.begin(), vertices.end());
    vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
    near.clear();
    nearSnapshot.clear();
    nearClearance.clear();
    nearPathSpeed.clear();
    select(solvent, positions, solvent.streamedTime(), executor);
}

void MembraneCoupling::addSnapshot(const std::vector<Vec3>& positions, double t) {
    const size_t nv = vertices.size(), k = snapshotTime.size();
    snapshotTime.push_back(t);
    snapshotX.resize((k + 1) * nv);
    Vec3* x = &snapshotX[k * nv];
    for (size_t q = 0; q < nv; q++)
        x[q] = positions[vertices[q]];
    // The farthest any vertex is now from where it was at each earlier snapshot (between snapshots it moved on a
    // straight line, so no farther than at one of them).
    for (size_t j = 0; j < k; j++) {
        const Vec3* y = &snapshotX[j * nv];
        double largest = 0;
        for (size_t q = 0; q < nv; q++) {
            const Vec3 d = x[q] - y[q];
            largest = std::max(largest, d.dot(d));
        }
        reach[j] = std::max(reach[j], std::sqrt(largest));
    }
    reach.push_back(0.0);
    nearTime = t;
    generation++; // the near particles that wait are now behind the present
}

void MembraneCoupling::select(MPCDSolvent& solvent, const std::vector<Vec3>& positions, double elapsed,
                              Executor& executor) {
    generation++;
    selections++;
    flipHeight = 0;
    // Bring the particles that have their own times to the present (freely: none of them can have met the
    // membrane since its last step), then the bulk: everything is at the present and the near particles are
    // chosen afresh.
    std::vector<int> kept;
    for (size_t n = 0; n < near.size(); n++)
        if (nearSnapshot[n] > 0) {
            solvent.streamParticle(near[n], snapshotTime[nearSnapshot[n]], elapsed);
            kept.push_back(near[n]);
        }
    if (elapsed > solvent.streamedTime())
        solvent.streamFree(elapsed, kept, executor);
    near.clear();
    nearSnapshot.clear();
    nearClearance.clear();
    nearPathSpeed.clear();
    snapshotTime.clear();
    snapshotX.clear();
    reach.clear();
    addSnapshot(positions, elapsed);
    const mpcd::Box& box = solvent.getBox();
    // The grid of the triangles where they are now; paths up to SELECTION_DILATION cells long (the margin for the
    // membrane's motion plus the particle's own path) are tested in one look-up.
    surface.setSurface(corners, positions, positions, 1.0, Vec3(box.L[0], box.L[1], box.L[2]), GRID * solvent.cellSize(),
                       sheared, SELECTION_DILATION, &executor);
    if (corners.empty())
        return;
    const double remaining = solvent.collisionTime() - elapsed, allowance = speedAllowance(solvent, remaining);
    const double unique = surface.uniqueReach();
    mpcd::ParticleArrays p = solvent.particles();
    if ((int) nearestTriangle.size() != p.count)
        nearestTriangle.assign(p.count, -1);
    // Each thread takes a range of the particles; their lists are joined in the particles' order.
    const int numThreads = inRanges(executor, p.count, 0, [&](Work& w, int begin, int end) {
        w.candidates.clear();
        w.clearances.clear();
        w.speeds.clear();
        for (int i = begin; i < end; i++) {
            const double r[3] = {p.x[i], p.y[i], p.z[i]};
            // The membrane may move by the margin before they are chosen again: a particle farther from every
            // triangle than its path and the margin cannot meet it before then (the cell masks rule out most).
            const double pathSpeed = std::sqrt(p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]) + allowance;
            const double farthest = pathSpeed * remaining + MARGIN;
            double clearance;
            if (farthest < unique) {
                if (!surface.mayHit(r, farthest))
                    continue;
                clearance = surface.clearance(r, farthest, w.scratch, &nearestTriangle[i]);
                if (clearance >= farthest)
                    continue;
            }
            else {
                // So fast (or the membrane so near its periodic image) that another image of the particle than
                // the one looked at may come within reach: near, whatever that image's distance. (Every other
                // image is at least uniqueReach >= 1 nm away, more than the MARGIN it keeps at most.)
                clearance = surface.clearance(r, MARGIN, w.scratch, &nearestTriangle[i]);
            }
            // It waits with the others for as long as its path plus the membrane's motion cannot reach across the
            // clearance it has now (at most MARGIN: see STEP_CLEARANCE_CAP).
            w.candidates.push_back(i);
            w.clearances.push_back(std::min(clearance, MARGIN));
            w.speeds.push_back(pathSpeed);
        }
    });
    for (int k = 0; k < numThreads; k++) {
        const Work& w = work[k];
        near.insert(near.end(), w.candidates.begin(), w.candidates.end());
        nearClearance.insert(nearClearance.end(), w.clearances.begin(), w.clearances.end());
        nearPathSpeed.insert(nearPathSpeed.end(), w.speeds.begin(), w.speeds.end());
    }
    nearSnapshot.assign(near.size(), 0);
}

std::string MembraneCoupling::farPathMessage(double path, double unique) {
    std::ostringstream m;
    m << "MPCDIntegrator: a solvent particle near a membrane can move " << path << " nm in one MD step, as far as "
      << "the membrane is from its own periodic image or from a Lees-Edwards boundary (" << unique << " nm), so its "
      << "contacts with the membrane could be missed: use a smaller step size (more MD steps per collision) or a "
      << "larger box";
    return m.str();
}

double MembraneCoupling::speedAllowance(const MPCDSolvent& solvent, double remaining) {
    // Walls and bounces only turn a particle around; the body force adds at most g t to its speed, and crossing
    // the Lees-Edwards boundary the velocity jump.
    const double* g = solvent.acceleration();
    const double gNorm = g == nullptr ? 0.0 : std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    return gNorm * remaining + std::abs(solvent.leesEdwards().velocityJump(solvent.getBox()));
}

void MembraneCoupling::bringUp(MPCDSolvent& solvent, size_t n) {
    const int latest = (int) snapshotTime.size() - 1, s = nearSnapshot[n];
    if (s == latest)
        return;
    // Its clearance at the present: less its path and the membrane's motion since.
    const double from = s == 0 ? solvent.streamedTime() : snapshotTime[s];
    nearClearance[n] = std::max(0.0, nearClearance[n] - nearPathSpeed[n] * (nearTime - from) - reach[s]);
    solvent.streamParticle(near[n], from, nearTime);
    nearSnapshot[n] = latest;
}

const std::vector<int>& MembraneCoupling::streamed(Executor& executor) {
    activeList.clear();
    if (solvent_ == nullptr)
        return activeList;
    // Each thread a range of the near entries; their lists are joined in the particles' order.
    const int numThreads = inRanges(executor, (int) near.size(), MIN_NEAR_FOR_THREADS, [&](Work& w, int begin, int end) {
        w.candidates.clear();
        w.moved = false;
        for (int n = begin; n < end; n++)
            if (nearSnapshot[n] > 0) {
                w.moved = w.moved || nearSnapshot[n] + 1 != (int) snapshotTime.size();
                bringUp(*solvent_, n);
                w.candidates.push_back(near[n]);
            }
    });
    bool moved = false;
    for (int k = 0; k < numThreads; k++) {
        moved = moved || work[k].moved;
        activeList.insert(activeList.end(), work[k].candidates.begin(), work[k].candidates.end());
    }
    if (moved)
        generation++;
    return activeList;
}

void MembraneCoupling::streamStep(MPCDSolvent& solvent, const std::vector<Vec3>& start, const std::vector<Vec3>& end,
                                  double dt, double tEnd, std::vector<Vec3>& velocities,
                                  const std::vector<double>& masses, Executor& executor) {
    if (corners.empty() || solvent.numParticles() == 0)
        return;
    solvent_ = &solvent;
    const double tStart = tEnd - dt;
    // Every particle that can meet the membrane in this step is near while no vertex has moved farther than the
    // margin (less the flips' tetrahedron heights) since they were chosen.
    addSnapshot(end, tEnd);
    if (reach[0] + flipHeight >= MARGIN || snapshotTime.size() > MAX_SNAPSHOTS) {
        select(solvent, start, tStart, executor);
        addSnapshot(end, tEnd);
    }
    const mpcd::Box& box = solvent.getBox();
    surface.setSurface(corners, start, end, dt, Vec3(box.L[0], box.L[1], box.L[2]), GRID * solvent.cellSize(), sheared, 0,
                       &executor);
    mpcd::ParticleArrays p = solvent.particles();
    const double* g = solvent.acceleration();
    const double allowance = speedAllowance(solvent, solvent.collisionTime() - tEnd), bulkTime = solvent.streamedTime();
    const int latest = (int) snapshotTime.size() - 1;
    // For the particles' clearances at the step's end (finishStep): how fast the farthest vertex has moved so far,
    // and the time left in the interval.
    stepReachRate = STEP_CLEARANCE_SPARE * reach[0] / (tEnd - snapshotTime[0]);
    stepRemaining = solvent.collisionTime() - tEnd;
    // Per snapshot: the time of the positions of the near particles that wait there (0: with the bulk), and the
    // farthest any vertex has moved since.
    from.resize(snapshotTime.size());
    for (size_t k = 0; k < snapshotTime.size(); k++)
        from[k] = k == 0 ? bulkTime : snapshotTime[k];
    // 1. Each thread a range of the near particles: those that could meet the membrane in this step (their path
    //    since their stored time plus the farthest any vertex has moved since then reaches across their
    //    clearance) stream freely to the step's start, then through the step, reflected at the triangles and the
    //    walls; the contacts are recorded in the particles' order. Velocities stay those before the step (with
    //    the kick). A particle that met nothing is done: into the box, its clearance at the step's end (3).
    const mpcd::LeesEdwards& le = solvent.leesEdwards();
    const double offset = le.offset(box, solvent.intervalStart() + tEnd), leJump = le.velocityJump(box);
    // A path in one step shorter than this can meet only the image of the membrane that bounce() looks at.
    const double unique = surface.uniqueReach();
    const int numThreads = solvent.withGeometry([&](const auto& geometry) {
        using G = std::decay_t<decltype(geometry)>;
        return inRanges(executor, (int) near.size(), MIN_NEAR_FOR_THREADS, [&](Work& w, int begin, int stop) {
            w.contacts.clear();
            w.contactParticle.clear();
            w.due.clear();
            w.contacted.clear();
            const int* snapshotOf = nearSnapshot.data();
            const double* speed = nearPathSpeed.data();
            const double* clearance = nearClearance.data();
            const double* start = from.data();
            const double* moved = reach.data();
            for (int n = begin; n < stop; n++) {
                const int s = snapshotOf[n];
                if (speed[n] * (tEnd - start[s]) + moved[s] < clearance[n])
                    continue;
                if (!(speed[n] * dt < unique))
                    throw OpenMM::OpenMMException(farPathMessage(speed[n] * dt, unique));
                w.due.push_back(n);
                const size_t contactsBefore = w.contacts.size();
                const int i = near[n];
                solvent.streamParticle(i, start[s], tStart);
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
                if (w.contacts.size() == contactsBefore)
                    finishStep(n, p, box, offset, leJump, allowance, latest, w.scratch); // its velocity stays as it is
                else
                    w.contacted.push_back(n);
            }
        });
    });
    bool any = false;
    for (int k = 0; k < numThreads; k++)
        any = any || !work[k].due.empty();
    if (any)
        generation++; // (their positions change)
    // 2. The collisions, one after another in the particles' order, with the vertices' present velocities.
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
                exchange(u, p.massOf(i), contact, velocities, masses);
            }
            p.vx[i] = u[0], p.vy[i] = u[1], p.vz[i] = u[2];
        }
    }
    // 3. The particles that had contacts (the others were done in 1): into the box, their clearance.
    for (int k = 0; k < numThreads; k++)
        for (int n : work[k].contacted)
            finishStep(n, p, box, offset, leJump, allowance, latest, work[0].scratch);
}

Vec3 MembraneCoupling::exchange(Vec3& u, double mass, const MembraneBounce::Contact& contact,
                                std::vector<Vec3>& velocities, const std::vector<double>& masses) {
    Vec3 contactVelocity;
    double inverseM = 0;
    for (int q = 0; q < 3; q++) {
        const int vertex = contact.corners[q];
        contactVelocity += velocities[vertex] * contact.weights[q];
        if (masses[vertex] > 0)
            inverseM += contact.weights[q] * contact.weights[q] / masses[vertex];
    }
    const double mu = mass / (1 + mass * inverseM);
    const Vec3 J = (u - contactVelocity) * (-2 * mu);
    u += J / mass;
    for (int q = 0; q < 3; q++) {
        const int vertex = contact.corners[q];
        if (masses[vertex] > 0)
            velocities[vertex] -= J * (contact.weights[q] / masses[vertex]);
    }
    return J;
}

void MembraneCoupling::finishStep(int n, const mpcd::ParticleArrays& p, const mpcd::Box& box, double offset,
                                  double leJump, double allowance, int latest, MembraneBounce::Scratch& scratch) {
    // Into the box (Lees–Edwards at the step's end); its clearance from the triangles at the step's end, to wait
    // for as long as it lasts.
    const int i = near[n];
    mpcd::wrapParticle(box, offset, leJump, p.x[i], p.y[i], p.z[i], p.vx[i]);
    const double r[3] = {p.x[i], p.y[i], p.z[i]};
    nearPathSpeed[n] = std::sqrt(p.vx[i] * p.vx[i] + p.vy[i] * p.vy[i] + p.vz[i] * p.vz[i]) + allowance;
    const double cap = std::min(STEP_CLEARANCE_CAP, (nearPathSpeed[n] + stepReachRate) * stepRemaining);
    int* hint = i < (int) nearestTriangle.size() ? &nearestTriangle[i] : nullptr; // none yet after a checkpoint
    nearClearance[n] = cap > 0 ? surface.clearance(r, cap, scratch, hint) : 0.0;
    nearSnapshot[n] = latest;
}

void MembraneCoupling::writeCheckpoint(std::ostream& out) const {
    checkpoint::writeVector(out, corners);
    checkpoint::write(out, (char) sheared);
    checkpoint::writeVector(out, near);
    checkpoint::writeVector(out, nearSnapshot);
    checkpoint::writeVector(out, nearClearance);
    checkpoint::writeVector(out, nearPathSpeed);
    checkpoint::writeVector(out, vertices);
    checkpoint::writeVector(out, snapshotTime);
    checkpoint::writeVector(out, reach);
    checkpoint::writeVector(out, snapshotX);
    checkpoint::write(out, flipHeight);
    checkpoint::write(out, bounces);
}

void MembraneCoupling::readCheckpoint(std::istream& in, int numSystemParticles) {
    using OpenMM::OpenMMException;
    if (solvent_ == nullptr)
        throw OpenMMException("MPCDIntegrator: internal error (coupling without solvent)");
    const int64_t numSolvent = solvent_->numParticles();
    checkpoint::readVector(in, corners, 3 * (int64_t) numSystemParticles * 3);
    for (int c : corners)
        if (c < 0 || c >= numSystemParticles)
            throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (triangle corners)");
    char s;
    checkpoint::read(in, s);
    sheared = s != 0;
    checkpoint::readVector(in, near, numSolvent);
    for (int i : near)
        if (i < 0 || i >= numSolvent)
            throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent)");
    checkpoint::readVector(in, nearSnapshot, numSolvent);
    checkpoint::readVector(in, nearClearance, numSolvent);
    checkpoint::readVector(in, nearPathSpeed, numSolvent);
    if (nearSnapshot.size() != near.size() || nearClearance.size() != near.size() || nearPathSpeed.size() != near.size())
        throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent)");
    checkpoint::readVector(in, vertices, numSystemParticles);
    for (int v : vertices)
        if (v < 0 || v >= numSystemParticles)
            throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (membrane vertices)");
    // streamStep() keeps at most MAX_SNAPSHOTS + 1 snapshots.
    checkpoint::readVector(in, snapshotTime, (int64_t) MAX_SNAPSHOTS + 1);
    checkpoint::readVector(in, reach, (int64_t) MAX_SNAPSHOTS + 1);
    checkpoint::readVector(in, snapshotX, (int64_t) snapshotTime.size() * (int64_t) vertices.size());
    checkpoint::read(in, flipHeight);
    checkpoint::read(in, bounces);
    flipSelection = -1; // the next flips are at another time than those before the checkpoint
    if (reach.size() != snapshotTime.size() || snapshotX.size() != snapshotTime.size() * vertices.size() ||
        (snapshotTime.empty() && !near.empty()))
        throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (vertex snapshots)");
    const double h = solvent_->collisionTime();
    for (size_t k = 0; k < snapshotTime.size(); k++)
        if (!(snapshotTime[k] >= 0 && snapshotTime[k] <= h * (1 + 1e-12)) || (k > 0 && !(snapshotTime[k] > snapshotTime[k - 1])) ||
            !(reach[k] >= 0 && std::isfinite(reach[k])))
            throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (vertex snapshots)");
    nearTime = snapshotTime.empty() ? solvent_->streamedTime() : snapshotTime.back();
    const double limit = solvent_->speedLimit();
    for (size_t q = 0; q < near.size(); q++)
        if (!(nearPathSpeed[q] >= 0 && nearPathSpeed[q] <= 3 * limit) || std::isnan(nearClearance[q]) ||
            nearSnapshot[q] < 0 || nearSnapshot[q] >= (int) snapshotTime.size())
            throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent)");
    for (double& c : nearClearance)
        c = std::min(c, MARGIN); // (a checkpoint of an older build may hold more: see STEP_CLEARANCE_CAP)
    if (!(flipHeight >= 0 && std::isfinite(flipHeight)))
        throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (near-membrane solvent margins)");
    for (const Vec3& r : snapshotX)
        if (!(std::isfinite(r[0]) && std::isfinite(r[1]) && std::isfinite(r[2])))
            throw OpenMMException("MPCDIntegrator: the checkpoint is corrupt (vertex snapshots)");
    generation++;
}

FlipVeto& MembraneCoupling::flipVeto(MPCDSolvent& solvent) {
    solvent_ = &solvent;
    veto.coupling = this;
    veto.binnedGeneration = -1;
    veto.upToDate = -1;
    return veto;
}

void MembraneCoupling::Veto::bin() {
    MembraneCoupling& c = *coupling;
    if (binnedGeneration == c.generation)
        return;
    const mpcd::Box& box = c.solvent_->getBox();
    const double a = c.solvent_->cellSize();
    for (int d = 0; d < 3; d++)
        n[d] = (int) std::lround(box.L[d] / a);
    auto cellOf = [&](double x, int d) {
        int k = (int) std::floor(x / a) % n[d];
        return k < 0 ? k + n[d] : k;
    };
    mpcd::ParticleArrays p = c.solvent_->particles();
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
    const mpcd::Box& box = c.solvent_->getBox();
    const double a = c.solvent_->cellSize();
    mpcd::ParticleArrays p = c.solvent_->particles();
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

double MembraneCoupling::flipDisplacementBound(const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l) {
    // A point p of the new triangle (k, i, l) is a i + (1 - a) q with q on kl. With m any point of ij and c any
    // of kl, q has a partner q' on the path k-m-l (which lies in the old triangles: k-m in (i, j, k), m-l in
    // (j, i, l)) at most |c - m| away (q = k + t (c - k) pairs with k + t (m - k), and likewise from l), and
    // a i + (1 - a) q' lies in the old triangle that holds q' and i, at most (1 - a)|c - m| from p; the same with
    // j for (l, j, k). So any pair (m, c) bounds the displacement, the nearest pair best: the lines' nearest
    // points, held to the segments, refined by projecting each onto the other segment.
    const Vec3 u = j - i, w = l - k, r = i - k;
    const double a = u.dot(u), b = u.dot(w), cc = w.dot(w), d = u.dot(r), e = w.dot(r);
    auto clamp = [](double x) { return std::isfinite(x) ? std::min(1.0, std::max(0.0, x)) : 0.0; };
    const double den = a * cc - b * b;
    double s = den > 1e-12 * a * cc ? clamp((b * e - cc * d) / den) : 0.0;
    double t = cc > 0 ? clamp((b * s + e) / cc) : 0.0;
    s = a > 0 ? clamp((b * t - d) / a) : 0.0;
    t = cc > 0 ? clamp((b * s + e) / cc) : 0.0;
    const Vec3 gap = (i + u * s) - (k + w * t);
    return std::sqrt(gap.dot(gap));
}

bool MembraneCoupling::Veto::forbids(const int (&particles)[4], const Vec3& i, const Vec3& j, const Vec3& k,
                                     const Vec3& l) {
    MembraneCoupling& c = *coupling;
    if (c.solvent_ == nullptr)
        return false;
    if (!c.near.empty()) {
        // The waiting particles are where they were at their own times: bring them all to the present.
        if (upToDate != c.generation) {
            const int latest = (int) c.snapshotTime.size() - 1;
            bool moved = false;
            for (size_t n = 0; n < c.near.size(); n++)
                if (c.nearSnapshot[n] != latest && (c.nearSnapshot[n] > 0 || c.nearTime > c.solvent_->streamedTime())) {
                    c.bringUp(*c.solvent_, n);
                    moved = true;
                }
            if (moved)
                c.generation++;
            upToDate = c.generation;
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
        Vec3 lo = i, hi = i;
        for (const Vec3& x : {j, k, l})
            for (int d = 0; d < 3; d++) {
                lo[d] = std::min(lo[d], x[d]);
                hi[d] = std::max(hi[d], x[d]);
            }
        forNearby(i, j, k, l, MARGIN, [&](int q, const Vec3& r) {
            double d2 = 0;
            for (int d = 0; d < 3; d++) {
                const double out = std::max({lo[d] - r[d], r[d] - hi[d], 0.0});
                d2 += out * out;
            }
            c.nearClearance[q] = std::min(c.nearClearance[q], std::sqrt(d2));
            return false;
        });
    }
    // For the particles not chosen: how far the surface may now be from where it was at the choice.
    if (!c.corners.empty())
        c.addFlipBound(particles, i, j, k, l);
    return false;
}

void MembraneCoupling::Veto::beginFlips(const std::vector<Vec3>& positions) {
    coupling->flipPositions = &positions;
}

void MembraneCoupling::addFlipBound(const int (&particles)[4], const Vec3& i, const Vec3& j, const Vec3& k,
                                    const Vec3& l) {
    // The flips before a step (one sweep per MembraneForce) all happen at one time. Their reference is the
    // surface before them, at the vertices' present positions: it is within flipHeight (the flips of earlier
    // times) plus the vertices' motion since the choice (reach[0]) of the surface then.
    const long long snapshots = (long long) snapshotTime.size();
    if (flipSelection != selections || flipSnapshots != snapshots) {
        flipSelection = selections;
        flipSnapshots = snapshots;
        flipBase = flipHeight;
        flipMade.clear();
        flipBefore = corners;
        flipBeforeBound.clear();
        flipAroundStart.clear();
    }
    auto key = [](int a, int b, int d) {
        std::array<int, 3> t = {a, b, d};
        std::sort(t.begin(), t.end());
        return t;
    };
    auto madeBound = [&](const std::array<int, 3>& t) {
        const auto found = flipMade.find(t);
        return found == flipMade.end() ? 0.0 : found->second;
    };
    const int pi = particles[0], pj = particles[1], pk = particles[2], pl = particles[3];
    // Each triangle made by these flips keeps a bound on its distance from the surface before them. The new
    // triangles are within flipDisplacementBound of the old ones, and so within that plus the old ones' bounds
    // (0 for triangles there before): flips one after another on shared triangles add up. Where that sum could
    // raise flipHeight, each new triangle is compared with the surface before itself, and the smaller bound kept.
    const double chain = flipDisplacementBound(i, j, k, l) + std::max(madeBound(key(pi, pj, pk)), madeBound(key(pi, pj, pl)));
    const double enough = std::max(FLIP_ENOUGH, flipHeight - flipBase - 2 * reach0());
    double bound1 = chain, bound2 = chain;
    if (chain > enough) {
        if (flipPositions == nullptr)
            throw OpenMM::OpenMMException("MPCDIntegrator: internal error (bond flips without the positions)");
        bound1 = std::min(chain, gapToSurfaceBefore({pk, pi, pl}, enough));
        bound2 = std::min(chain, gapToSurfaceBefore({pl, pj, pk}, std::max(enough, bound1)));
    }
    flipMade[key(pk, pi, pl)] = bound1;
    flipMade[key(pl, pj, pk)] = bound2;
    // A triangle made now moves on with its vertices, which may move back: from the choice to a later time it
    // stays within its distance now plus 2 reach[0] (now) plus their motion from the choice to then.
    flipHeight = std::max(flipHeight, std::max(bound1, bound2) + flipBase + 2 * reach0());
}

double MembraneCoupling::gapToSurfaceBefore(const std::array<int, 3>& triangle, double enough) {
    // The surface before the flips near the triangle: the triangles then at its three corners (a subset of the
    // surface: its distance is at least the surface's). A piece of the triangle is within the largest of its
    // corners' distances to any one of them (the distance to one triangle is convex), and the best of those
    // bounds the piece's distance from the surface. A piece whose bound exceeds `enough` (raised to the largest
    // bound found) is cut into four at its edges' midpoints, at most MAX_CUTS times: the result, the largest
    // bound of the pieces, is either at most `enough` or what the finest pieces give.
    const std::vector<Vec3>& x = *flipPositions;
    if (flipAroundStart.empty()) {
        // The triangles before at each vertex, and their records.
        flipAroundStart.assign(vertices.size() + 1, 0);
        for (int corner : flipBefore)
            if (vertexSlot(corner) >= 0)
                flipAroundStart[vertexSlot(corner) + 1]++;
        for (size_t v = 1; v < flipAroundStart.size(); v++)
            flipAroundStart[v] += flipAroundStart[v - 1];
        flipAround.resize(flipAroundStart.back());
        std::vector<int> fill(flipAroundStart.begin(), flipAroundStart.end() - 1);
        for (size_t q = 0; q < flipBefore.size(); q++)
            if (vertexSlot(flipBefore[q]) >= 0)
                flipAround[fill[vertexSlot(flipBefore[q])]++] = (int) (q / 3);
        flipBeforeBound.resize(flipBefore.size() / 3);
        for (size_t t = 0; t < flipBeforeBound.size(); t++) {
            const int* c = &flipBefore[3 * t];
            flipBeforeBound[t] = MembraneBounce::Bound::of(x[c[0]], x[c[1]], x[c[2]]);
        }
    }
    std::vector<int> nearby;
    for (int corner : triangle) {
        const int v = vertexSlot(corner);
        if (v >= 0)
            nearby.insert(nearby.end(), flipAround.begin() + flipAroundStart[v], flipAround.begin() + flipAroundStart[v + 1]);
    }
    std::sort(nearby.begin(), nearby.end());
    nearby.erase(std::unique(nearby.begin(), nearby.end()), nearby.end());
    std::vector<const MembraneBounce::Bound*> before;
    for (int t : nearby) {
        const MembraneBounce::Bound& b = flipBeforeBound[t];
        const Vec3 m = b.ab.cross(b.ac);
        if (m.dot(m) > 1e-12 * b.abab * b.acac)
            before.push_back(&b); // (a degenerate triangle is left out: fewer triangles only enlarge the bound)
    }
    const size_t n = before.size();
    if (n == 0) {
        // Every point of the triangle is within its longest edge of its corners, which lie on the surface.
        const Vec3 &a = x[triangle[0]], &b = x[triangle[1]], &c = x[triangle[2]];
        return std::max({enough, MembraneBounce::Bound::length(b - a), MembraneBounce::Bound::length(c - b),
                         MembraneBounce::Bound::length(a - c)});
    }
    constexpr int MAX_CUTS = 5;
    std::vector<double> gaps; // per point: its distance to each triangle before, n at a time
    auto gapsAt = [&](const Vec3& p) {
        const size_t at = gaps.size();
        for (const MembraneBounce::Bound* b : before)
            gaps.push_back(b->distance(p, std::abs(b->normal.dot(p) - b->offset)));
        return at;
    };
    struct Piece {
        Vec3 p[3];
        size_t g[3];
        int cuts;
    };
    const Vec3 &a = x[triangle[0]], &b = x[triangle[1]], &c = x[triangle[2]];
    std::vector<Piece> pieces = {Piece{{a, b, c}, {gapsAt(a), gapsAt(b), gapsAt(c)}, 0}};
    double largest = enough;
    while (!pieces.empty()) {
        const Piece s = pieces.back();
        pieces.pop_back();
        double best = INFINITY;
        for (size_t t = 0; t < n; t++)
            best = std::min(best, std::max({gaps[s.g[0] + t], gaps[s.g[1] + t], gaps[s.g[2] + t]}));
        if (best <= largest)
            continue;
        if (s.cuts == MAX_CUTS) {
            largest = best;
            continue;
        }
        const Vec3 m01 = (s.p[0] + s.p[1]) * 0.5, m12 = (s.p[1] + s.p[2]) * 0.5, m20 = (s.p[2] + s.p[0]) * 0.5;
        const size_t h01 = gapsAt(m01), h12 = gapsAt(m12), h20 = gapsAt(m20);
        pieces.push_back(Piece{{s.p[0], m01, m20}, {s.g[0], h01, h20}, s.cuts + 1});
        pieces.push_back(Piece{{m01, s.p[1], m12}, {h01, s.g[1], h12}, s.cuts + 1});
        pieces.push_back(Piece{{m20, m12, s.p[2]}, {h20, h12, s.g[2]}, s.cuts + 1});
        pieces.push_back(Piece{{m01, m12, m20}, {h01, h12, h20}, s.cuts + 1});
    }
    return largest;
}
