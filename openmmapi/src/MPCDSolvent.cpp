#include "internal/MPCDSolvent.h"
#include "internal/mpcd/Random.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <cmath>
#include <functional>
#include <istream>
#include <ostream>
#include <sstream>
#include <type_traits>

using namespace VesiclePlugin;
using OpenMM::OpenMMException;
using OpenMM::Vec3;

namespace {

[[noreturn]] void fail(const std::string& message) {
    throw OpenMMException("MPCDIntegrator: " + message);
}

bool isMultiple(double length, double unit) {
    const double ratio = length / unit;
    return std::abs(ratio - std::round(ratio)) <= 1e-9 * std::max(1.0, ratio);
}

template <class T>
void writeValue(std::ostream& out, const T& value) {
    out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <class T>
void readValue(std::istream& in, T& value) {
    in.read(reinterpret_cast<char*>(&value), sizeof(T));
    if (!in)
        fail("the checkpoint is truncated or not an MPCDIntegrator checkpoint");
}

void writeArray(std::ostream& out, const std::vector<double>& a) {
    writeValue(out, (int64_t) a.size());
    out.write(reinterpret_cast<const char*>(a.data()), a.size() * sizeof(double));
}

void readArray(std::istream& in, std::vector<double>& a) {
    int64_t n;
    readValue(in, n);
    if (n < 0 || n > (int64_t(1) << 34))
        fail("the checkpoint is corrupt");
    a.resize(n);
    in.read(reinterpret_cast<char*>(a.data()), n * sizeof(double));
    if (!in)
        fail("the checkpoint is truncated");
}

const int64_t CHECKPOINT_MAGIC = 0x4d504344766573; // "MPCDves"

// The solvent storage is permuted into cell order every this many collisions, for memory locality in the
// collision (the user sees the particles in their own order: see ids).
const int SORT_INTERVAL = 20;

void resetIds(std::vector<int>& ids, int n) {
    ids.resize(n);
    for (int i = 0; i < n; i++)
        ids[i] = i;
}

} // namespace

MPCDSettings MPCDSettings::fromIntegrator(const MPCDIntegrator& integrator) {
    MPCDSettings s;
    s.kT = integrator.getKT();
    s.h = integrator.getCollisionTime();
    s.alpha = integrator.getRotationAngle();
    s.cellSize = integrator.getCellSize();
    s.density = integrator.getSolventDensity();
    s.mass = integrator.getSolventMass();
    s.thermostat = integrator.getThermostat();
    integrator.getBodyAcceleration(s.acceleration[0], s.acceleration[1], s.acceleration[2]);
    s.shearRate = integrator.getShearRate();
    s.geometry = integrator.getGeometry();
    s.wallSize = integrator.getWallSize();
    s.wallScheme = integrator.getWallScheme();
    s.seed = (uint64_t) (uint32_t) integrator.getRandomNumberSeed();
    const double dt = integrator.getStepSize();
    if (!(s.kT > 0 && std::isfinite(s.kT)))
        fail("kT must be positive");
    if (!(s.h > 0 && std::isfinite(s.h)))
        fail("the collision time must be positive");
    if (!(dt > 0 && std::isfinite(dt)))
        fail("the step size must be positive");
    if (!isMultiple(s.h, dt) || std::round(s.h / dt) < 1) {
        std::stringstream m;
        m << "the collision time " << s.h << " ps is not an integer multiple of the step size " << dt << " ps";
        fail(m.str());
    }
    if (!(s.alpha > 0 && s.alpha <= M_PI))
        fail("the rotation angle must be in (0, pi] radians, got " + std::to_string(s.alpha));
    if (!(s.cellSize > 0 && std::isfinite(s.cellSize)))
        fail("the cell size must be positive");
    if (!(s.density >= 0 && std::isfinite(s.density)))
        fail("the solvent density must be >= 0");
    if (!(s.mass > 0 && std::isfinite(s.mass)))
        fail("the solvent mass must be positive");
    for (double g : s.acceleration)
        if (!std::isfinite(g))
            fail("the body acceleration must be finite");
    if (!std::isfinite(s.shearRate))
        fail("the shear rate must be finite");
    if (s.geometry != MPCDIntegrator::Periodic && s.shearRate != 0)
        fail("Lees-Edwards shear needs the periodic geometry (no walls)");
    if (s.geometry == MPCDIntegrator::Capillary && (s.acceleration[0] != 0 || s.acceleration[1] != 0))
        fail("in a capillary the body acceleration must be along its axis (z)");
    return s;
}

void MPCDSolvent::initialize(const MPCDSettings& newSettings, const Vec3& boxLengths, const std::vector<double>& positions,
                             const std::vector<double>& velocities) {
    settings = newSettings;
    const double a = settings.cellSize;
    for (int d = 0; d < 3; d++) {
        if (!isMultiple(boxLengths[d], a)) {
            std::stringstream m;
            m << "the box edge " << "xyz"[d] << " = " << boxLengths[d] << " nm is not an integer multiple of the cell size "
              << a << " nm";
            fail(m.str());
        }
        if (std::round(boxLengths[d] / a) < 3)
            fail(std::string("the box is too small: at least 3 cells along ") + "xyz"[d] + " are needed");
    }
    box = mpcd::Box(boxLengths[0], boxLengths[1], boxLengths[2]);
    const double cellVolume = a * a * a;
    double freeVolume = box.L[0] * box.L[1] * box.L[2];
    if (settings.geometry == MPCDIntegrator::Capillary) {
        const double R = settings.wallSize;
        if (!(R > 0) || R > 0.5 * (std::min(box.L[0], box.L[1]) - a))
            fail("the capillary radius " + std::to_string(R) + " nm must be positive and leave at least one cell between "
                 "the capillary and the box edges (radius <= (min(Lx, Ly) - a)/2)");
        cylinder = mpcd::Cylinder(box, R);
        freeVolume = M_PI * R * R * box.L[2];
        if (settings.wallScheme == MPCDIntegrator::MirrorImages && R + std::sqrt(2.0) * a > 0.5 * std::min(box.L[0], box.L[1]))
            fail("the capillary radius " + std::to_string(R) + " nm leaves no room for the wall images: radius + "
                 "sqrt(2) a must be at most min(Lx, Ly)/2");
    }
    else if (settings.geometry == MPCDIntegrator::Slit) {
        const double H = settings.wallSize;
        if (!(H > 0) || H > 0.5 * (box.L[2] - a))
            fail("the slit half-width " + std::to_string(H) + " nm must be positive and at most (Lz - a)/2");
        slit = mpcd::Slit(box, H);
        freeVolume = 2 * H * box.L[0] * box.L[1];
        if (settings.wallScheme == MPCDIntegrator::MirrorImages && H + a > 0.5 * box.L[2])
            fail("the slit half-width " + std::to_string(H) + " nm leaves no room for the wall images: H + a must be "
                 "at most Lz/2");
    }
    le = mpcd::LeesEdwards(settings.shearRate);
    srd = mpcd::SRDParameters();
    updateSettings(settings);
    srd.virtualDensity = settings.geometry == MPCDIntegrator::Periodic ? 0 : (int) std::lround(settings.density);
    srd.wallScheme = settings.wallScheme == MPCDIntegrator::Lamura ? mpcd::WallScheme::Lamura : mpcd::WallScheme::Images;
    imageCells.setGrid(box, a);
    if (settings.geometry != MPCDIntegrator::Periodic && std::abs(settings.density - srd.virtualDensity) > 1e-9)
        fail("with walls the solvent density must be an integer (the number of virtual particles per cut cell)");
    time = 0;
    collisions = 0;
    solvent = mpcd::ParticleStorage();
    solvent.uniformMass = settings.mass;
    cells.setGrid(box, a);
    soluteCells.setGrid(box, a);
    if (!positions.empty()) {
        setPositions(positions);
        if (!velocities.empty())
            setVelocities(velocities);
        else {
            mpcd::Xoshiro256ss rng(settings.seed ^ 0x9E3779B97F4A7C15ULL);
            const double sigma = std::sqrt(settings.kT / settings.mass);
            for (int i = 0; i < solvent.size(); i++) {
                solvent.vx[i] = sigma * rng.gaussian() + le.meanVx(box, solvent.z[i]);
                solvent.vy[i] = sigma * rng.gaussian();
                solvent.vz[i] = sigma * rng.gaussian();
            }
        }
        return;
    }
    if (!velocities.empty())
        fail("solvent velocities were set without positions");
    // Fill: uniform in the free volume, Maxwell–Boltzmann velocities without net momentum, plus the shear profile.
    const long long count = std::llround(settings.density * freeVolume / cellVolume);
    if (count > (1LL << 31) - 1)
        fail("too many solvent particles");
    solvent.resize((int) count);
    mpcd::Xoshiro256ss rng(settings.seed ^ 0x5DEECE66DULL);
    const double sigma = std::sqrt(settings.kT / settings.mass);
    double mean[3] = {0, 0, 0};
    for (int i = 0; i < count; i++) {
        double r[3];
        do {
            for (int d = 0; d < 3; d++)
                r[d] = rng.uniform() * box.L[d];
        } while (isOutside(r));
        solvent.x[i] = r[0];
        solvent.y[i] = r[1];
        solvent.z[i] = r[2];
        solvent.vx[i] = sigma * rng.gaussian();
        solvent.vy[i] = sigma * rng.gaussian();
        solvent.vz[i] = sigma * rng.gaussian();
        mean[0] += solvent.vx[i];
        mean[1] += solvent.vy[i];
        mean[2] += solvent.vz[i];
    }
    for (int i = 0; i < count; i++) {
        solvent.vx[i] += le.meanVx(box, solvent.z[i]) - mean[0] / count;
        solvent.vy[i] -= mean[1] / count;
        solvent.vz[i] -= mean[2] / count;
    }
    resetIds(ids, (int) count);
    cells.reserve((int) count);
}

void MPCDSolvent::updateSettings(const MPCDSettings& s) {
    srd.alpha = s.alpha;
    srd.kT = s.kT;
    srd.solventMass = s.mass;
    srd.thermostat = s.thermostat ? mpcd::Thermostat::MaxwellBoltzmann : mpcd::Thermostat::None;
    if (s.shearRate != le.shearRate)
        le.changeRate(box, s.shearRate, time);
    for (int d = 0; d < 3; d++)
        settings.acceleration[d] = s.acceleration[d];
    settings.kT = s.kT;
    settings.alpha = s.alpha;
    settings.thermostat = s.thermostat;
    settings.shearRate = s.shearRate;
}

bool MPCDSolvent::isOutside(const double* r) const {
    return withGeometry([&](const auto& geometry) { return geometry.isOutside(r); });
}

template <class G>
static long long bounceFromWalls(const G& geometry, const mpcd::Box& box, std::vector<Vec3>& x, std::vector<Vec3>& v,
                                 const std::vector<double>& masses, const std::vector<Vec3>& start, double dt) {
    long long bounces = 0;
    const double zero[3] = {0, 0, 0};
    for (size_t i = 0; i < x.size(); i++) {
        if (masses[i] <= 0)
            continue;
        // The walls are tested in the box ([0, L) along every axis); System positions are not wrapped.
        double shift[3], r[3], end[3];
        for (int d = 0; d < 3; d++) {
            shift[d] = box.L[d] * std::floor(start[i][d] * box.invL[d]);
            end[d] = x[i][d] - shift[d];
        }
        if (!geometry.isOutside(end))
            continue;
        double u[3] = {v[i][0], v[i][1], v[i][2]};
        for (int d = 0; d < 3; d++)
            r[d] = start[i][d] - shift[d];
        double remaining = dt;
        for (int k = 0; k < 16 && remaining > 0; k++) {
            const double left = geometry.detectCollision(r, u, remaining, zero);
            if (left > 0)
                bounces++;
            remaining = left;
        }
        if (geometry.isOutside(r))
            geometry.clampInside(r);
        x[i] = Vec3(r[0] + shift[0], r[1] + shift[1], r[2] + shift[2]);
        v[i] = Vec3(u[0], u[1], u[2]);
    }
    return bounces;
}

long long MPCDSolvent::confine(std::vector<Vec3>& x, std::vector<Vec3>& v, const std::vector<double>& masses,
                               const std::vector<Vec3>& start, double dt) const {
    return withGeometry([&](const auto& geometry) {
        return std::decay_t<decltype(geometry)>::hasWalls ? bounceFromWalls(geometry, box, x, v, masses, start, dt)
                                                          : 0LL;
    });
}

void MPCDSolvent::streamAndCollide(const std::vector<Vec3>& positions, std::vector<Vec3>& velocities,
                                   const std::vector<double>& masses, Executor& executor) {
    withGeometry([&](const auto& geometry) { step(geometry, positions, velocities, masses, executor); });
}

void MPCDSolvent::clearNear() {
    near.clear();
    nearActive.clear();
    nearClearance.clear();
    nearPathSpeed.clear();
    numLazy = 0;
    bulkTime = 0;
    nearTime = 0;
}

void MPCDSolvent::selectNearMembrane(MembraneBounce& membrane, double margin) {
    clearNear();
    addNearMembrane(membrane, margin, 0.0);
}

void MPCDSolvent::addNearMembrane(MembraneBounce& membrane, double margin, double elapsed) {
    nearGeneration++;
    veto.solvent = this;
    veto.flipHeight = 0;
    // Keep the particles that stream with the MD steps already; all others are chosen again.
    std::vector<char> isActive(solvent.size(), 0);
    size_t kept = 0;
    for (size_t n = 0; n < near.size(); n++)
        if (nearActive[n]) {
            isActive[near[n]] = 1;
            near[kept] = near[n];
            nearActive[kept] = 1;
            nearClearance[kept] = 0;
            nearPathSpeed[kept] = 0;
            kept++;
        }
    near.resize(kept);
    nearActive.resize(kept);
    nearClearance.resize(kept);
    nearPathSpeed.resize(kept);
    numLazy = 0;
    if (elapsed > bulkTime) {
        // Bring the others to the present: they stream freely (the membrane was out of their reach so far).
        mpcd::ParticleArrays p = solvent.view();
        const double* g = acceleration();
        for (int i = 0; i < solvent.size(); i++)
            if (!isActive[i])
                streamOne(p, i, time + elapsed, elapsed - bulkTime, g);
        bulkTime = elapsed;
    }
    nearTime = elapsed;
    nearMargin = margin;
    const double g = std::sqrt(settings.acceleration[0] * settings.acceleration[0] +
                               settings.acceleration[1] * settings.acceleration[1] +
                               settings.acceleration[2] * settings.acceleration[2]);
    const double remaining = settings.h - elapsed;
    for (int i = 0; i < solvent.size(); i++) {
        if (isActive[i])
            continue;
        const double r[3] = {solvent.x[i], solvent.y[i], solvent.z[i]};
        const double speed = std::sqrt(solvent.vx[i] * solvent.vx[i] + solvent.vy[i] * solvent.vy[i] +
                                       solvent.vz[i] * solvent.vz[i]);
        // Walls and bounces only turn a particle around: its path over the rest of the interval is at most
        // (|v| + g t) t long. The margin covers how far the membrane itself moves (the kernel checks it).
        const double pathSpeed = speed + g * remaining;
        if (!membrane.mayHit(r, pathSpeed * remaining + margin))
            continue;
        // It waits with the others (lazy) for as long as its path plus the membrane's motion cannot reach
        // across the clearance it has now.
        near.push_back(i);
        nearActive.push_back(0);
        nearClearance.push_back(membrane.clearance(r, margin));
        nearPathSpeed.push_back(pathSpeed);
        numLazy++;
    }
}

void MPCDSolvent::activate(size_t n, double elapsed) {
    if (nearActive[n])
        return;
    if (elapsed > bulkTime) {
        mpcd::ParticleArrays p = solvent.view();
        streamOne(p, near[n], time + elapsed, elapsed - bulkTime, acceleration());
    }
    nearActive[n] = 1;
    numLazy--;
}

void MPCDSolvent::activateAll() {
    if (numLazy == 0)
        return;
    for (size_t n = 0; n < near.size(); n++)
        activate(n, nearTime);
    nearGeneration++;
}

const double* MPCDSolvent::acceleration() const {
    const double* g = settings.acceleration;
    return g[0] != 0 || g[1] != 0 || g[2] != 0 ? g : nullptr;
}

void MPCDSolvent::streamOne(mpcd::ParticleArrays& p, int i, double tEnd, double dt, const double* g) {
    withGeometry([&](const auto& geometry) { mpcd::stream(geometry, box, le, tEnd, p, i, i + 1, dt, g); });
}

void MPCDSolvent::saveNear(std::vector<double>& backup) const {
    backup.resize(7 * near.size() + 3);
    for (size_t n = 0; n < near.size(); n++) {
        const int i = near[n];
        double* q = &backup[7 * n];
        q[0] = solvent.x[i], q[1] = solvent.y[i], q[2] = solvent.z[i];
        q[3] = solvent.vx[i], q[4] = solvent.vy[i], q[5] = solvent.vz[i];
        q[6] = nearActive[n];
    }
    double* tail = &backup[7 * near.size()];
    tail[0] = (double) membraneBounces;
    tail[1] = nearTime;
    tail[2] = (double) numLazy;
}

void MPCDSolvent::restoreNear(const std::vector<double>& backup) {
    if (backup.size() != 7 * near.size() + 3)
        throw OpenMM::OpenMMException("MPCDIntegrator: internal error (near-membrane backup)");
    for (size_t n = 0; n < near.size(); n++) {
        const int i = near[n];
        const double* q = &backup[7 * n];
        solvent.x[i] = q[0], solvent.y[i] = q[1], solvent.z[i] = q[2];
        solvent.vx[i] = q[3], solvent.vy[i] = q[4], solvent.vz[i] = q[5];
        nearActive[n] = (char) q[6];
    }
    const double* tail = &backup[7 * near.size()];
    membraneBounces = (long long) tail[0];
    nearTime = tail[1];
    numLazy = (long long) tail[2];
    nearGeneration++;
}

void MPCDSolvent::streamNearMembrane(MembraneBounce& membrane, double dt, double tEnd, double displacement,
                                     std::vector<Vec3>& velocities, const std::vector<double>& masses,
                                     Executor& executor) {
    withGeometry([&](const auto& geometry) {
        streamNear(geometry, membrane, dt, tEnd, displacement, velocities, masses, executor);
    });
}

namespace {
const double ZERO_ACCELERATION[3] = {0.0, 0.0, 0.0};
constexpr int MAX_WALL_PASSES = 16;
} // namespace

template <class G>
void MPCDSolvent::streamNear(const G& geometry, MembraneBounce& membrane, double dt, double tEnd, double displacement,
                             std::vector<Vec3>& velocities, const std::vector<double>& masses, Executor& executor) {
    mpcd::ParticleArrays p = solvent.view();
    const double* g = acceleration();
    const double tStart = tEnd - dt;
    // (Flips shorten the waiting particles' clearances where they happen: Veto::shortenClearances.)
    const double membraneMotion = displacement;
    nearGeneration++;
    // Each thread takes a range of the near particles; their impulses for the vertices are applied afterwards in
    // the particles' order, so the result does not depend on the number of threads. Below
    // MIN_NEAR_FOR_THREADS particles one thread is faster.
    Executor serial;
    Executor& run = near.size() >= MIN_NEAR_FOR_THREADS ? executor : serial;
    const int numThreads = run.numThreads();
    if ((int) nearThreads.size() < numThreads)
        nearThreads.resize(numThreads);
    run.run([&](int k) {
        NearThread& work = nearThreads[k];
        work.impulses.clear();
        work.bounces = 0;
        work.activated = 0;
        int begin, end;
        Executor::splitRange((int) near.size(), numThreads, k, begin, end);
        for (int n = begin; n < end; n++) {
            const int i = near[n];
            if (!nearActive[n]) {
                // Still out of reach by the end of this step: it waits (its path since bulkTime is at most
                // pathSpeed (tEnd - bulkTime) long, and no vertex has moved farther than membraneMotion since).
                if (nearPathSpeed[n] * (tEnd - bulkTime) + membraneMotion < nearClearance[n])
                    continue;
                if (tStart > bulkTime)
                    streamOne(p, i, time + tStart, tStart - bulkTime, g);
                nearActive[n] = 1;
                work.activated++;
            }
            double r[3] = {p.x[i], p.y[i], p.z[i]}, v[3] = {p.vx[i], p.vy[i], p.vz[i]};
            // The body force as a kick at the step's start: the path within the step is then straight, as the
            // contact test with the moving triangles assumes (a parabola could carry a particle that has just
            // bounced back across). Over an MD step this differs from the exact parabola by g dt^2 / 2.
            if (g != nullptr)
                for (int d = 0; d < 3; d++)
                    v[d] += g[d] * dt;
            // Membrane contacts, then the walls; after a wall bounce the new path is tested against the
            // membrane again, for the rest of the step.
            double t = 0;
            for (int pass = 0; pass < MAX_WALL_PASSES; pass++) {
                work.bounces += membrane.bounce(r, v, t, settings.mass, masses, work.scratch, work.impulses);
                const double left = geometry.detectCollision(r, v, dt - t, ZERO_ACCELERATION);
                if (!(left > 0))
                    break;
                t = dt - left;
            }
            if (G::hasWalls && geometry.isOutside(r))
                geometry.clampInside(r);
            mpcd::wrapParticle(box, le.offset(box, time + tEnd), le.velocityJump(box), r[0], r[1], r[2], v[0]);
            p.x[i] = r[0], p.y[i] = r[1], p.z[i] = r[2];
            p.vx[i] = v[0], p.vy[i] = v[1], p.vz[i] = v[2];
        }
    });
    for (int k = 0; k < numThreads; k++) {
        MembraneBounce::apply(nearThreads[k].impulses, velocities, masses);
        membraneBounces += nearThreads[k].bounces;
        numLazy -= nearThreads[k].activated;
    }
    nearTime = tEnd;
}

template <class G>
void MPCDSolvent::step(const G& geometry, const std::vector<Vec3>& positions, std::vector<Vec3>& velocities,
                       const std::vector<double>& masses, Executor& executor) {
    const int numThreads = executor.numThreads();
    mpcd::ParticleArrays p = solvent.view();
    const double* g = nullptr;
    if (settings.acceleration[0] != 0 || settings.acceleration[1] != 0 || settings.acceleration[2] != 0)
        g = settings.acceleration;
    const double tEnd = time + settings.h;
    const bool measureStress = !G::hasWalls && le.shearRate != 0;
    flux.assign(numThreads, 0.0);
    // Stream and bin in chunks that stay in cache: the grid shift and the Lees–Edwards offset at the end of the
    // streaming step are known beforehand.
    double shift[3];
    mpcd::CellList::drawShift(settings.seed, collisions, settings.cellSize, shift);
    cells.setShift(shift);
    cells.reserve(p.count);
    const double offsetEnd = le.offset(box, tEnd);
    // The particles near a membrane have streamed with the MD steps already: keep them as they are.
    // (Those still waiting, lazy, stream with the others.)
    nearState.resize(6 * near.size());
    for (size_t n = 0; n < near.size(); n++) {
        if (!nearActive[n])
            continue;
        const int i = near[n];
        double* q = &nearState[6 * n];
        q[0] = p.x[i], q[1] = p.y[i], q[2] = p.z[i], q[3] = p.vx[i], q[4] = p.vy[i], q[5] = p.vz[i];
    }
    executor.run([&](int k) {
        int begin, end;
        Executor::splitRange(p.count, numThreads, k, begin, end);
        if (measureStress)
            flux[k] = kineticFlux(begin, end);
        const int chunk = 2048;
        for (int b = begin; b < end; b += chunk) {
            const int e = std::min(end, b + chunk);
            mpcd::stream(geometry, box, le, tEnd, p, b, e, settings.h - bulkTime, g);
            cells.assign(p, offsetEnd, b, e);
        }
    });
    for (size_t n = 0; n < near.size(); n++) {
        if (!nearActive[n])
            continue;
        const int i = near[n];
        const double* q = &nearState[6 * n];
        p.x[i] = q[0], p.y[i] = q[1], p.z[i] = q[2], p.vx[i] = q[3], p.vy[i] = q[4], p.vz[i] = q[5];
        cells.assign(p, offsetEnd, i, i + 1);
    }
    clearNear();
    time = tEnd;

    // The System's particles that move (mass > 0) join the collision, wrapped into the box like the solvent.
    const double offset = le.offset(box, time), jump = le.velocityJump(box);
    solutes.uniformMass = 1.0;
    soluteIndex.clear();
    for (int i = 0; i < (int) masses.size(); i++)
        if (masses[i] > 0)
            soluteIndex.push_back(i);
    const int ns = (int) soluteIndex.size();
    solutes.resize(ns);
    solutes.mass.resize(ns);
    soluteWrap.resize(ns);
    for (int k = 0; k < ns; k++) {
        const int i = soluteIndex[k];
        double x = positions[i][0], y = positions[i][1], z = positions[i][2], vx = velocities[i][0];
        if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(z)))
            fail("the position of particle " + std::to_string(i) + " is not finite");
        const double nz = std::floor(z * box.invL[2]);
        mpcd::wrapParticle(box, offset, jump, x, y, z, vx);
        solutes.x[k] = x;
        solutes.y[k] = y;
        solutes.z[k] = z;
        solutes.vx[k] = vx;
        solutes.vy[k] = velocities[i][1];
        solutes.vz[k] = velocities[i][2];
        solutes.mass[k] = masses[i];
        soluteWrap[k] = (int) nz;
    }
    // The bulk collides without sorting (mpcd::BulkCollision): then the sort only runs to reorder.
    const bool bulk = mpcd::BulkCollision::applies(G::hasWalls, le.velocityJump(box), measureStress, p);
    cells.skipNextSort(bulk && collisions % SORT_INTERVAL != 0);
    cells.setExecutor(&executor); // reorderParticles on the threads too
    cells.sortParallel(p.count, numThreads, [&](const std::function<void(int)>& fn) { executor.run(fn); });
    if (collisions % SORT_INTERVAL == 0)
        cells.reorderParticles(p, ids.data());
    mpcd::ParticleArrays sv = solutes.view();
    if (ns > 0)
        soluteCells.build(sv, offset, shift);
    if (bulk) {
        auto run = [&](const std::function<void(int)>& fn) { executor.run(fn); };
        if (bulkCollision.collide(srd, cells, p, ns > 0 ? &soluteCells : nullptr, ns > 0 ? &sv : nullptr,
                                  settings.seed, collisions, numThreads, run)) {
            for (int k = 0; k < ns; k++)
                velocities[soluteIndex[k]] = Vec3(solutes.vx[k] + soluteWrap[k] * le.velocityJump(box),
                                                  solutes.vy[k], solutes.vz[k]);
            collisions++;
            return;
        }
        cells.sortParallel(p.count, numThreads, run); // the fixed-point sums cannot hold the velocities
    }
    // Virtual particles of the cut cells as mirror images of the real ones (see MPCDIntegrator::WallScheme).
    const bool useImages = G::hasWalls && srd.wallScheme == mpcd::WallScheme::Images;
    mpcd::ParticleArrays iv;
    if (useImages) {
        mpcd::buildWallImages(geometry, settings.cellSize, p, images);
        iv = images.view();
        imageCells.build(iv, offset, shift);
    }
    const int numCells = cells.numCells();
    stats.assign(numThreads, mpcd::CollisionStats());
    executor.run([&](int k) {
        int begin, end;
        Executor::splitRange(numCells, numThreads, k, begin, end);
        stats[k].wantMoment = measureStress;
        mpcd::collide(srd, geometry, le, time, cells, p, ns > 0 ? &soluteCells : nullptr, ns > 0 ? &sv : nullptr,
                      settings.seed, collisions, begin, end, &stats[k], useImages ? &imageCells : nullptr,
                      useImages ? &iv : nullptr);
    });
    if (measureStress) {
        const double volume = box.L[0] * box.L[1] * box.L[2];
        for (int k = 0; k < numThreads; k++) {
            stressKinetic += -flux[k];
            stressCollisional += -stats[k].collisionMoment[0][2] / (volume * settings.h);
        }
        stressSteps++;
    }
    // Back to the System's frame: undo the velocity jump of the Lees–Edwards image.
    for (int k = 0; k < ns; k++)
        velocities[soluteIndex[k]] = Vec3(solutes.vx[k] + soluteWrap[k] * jump, solutes.vy[k], solutes.vz[k]);
    collisions++;
}

double MPCDSolvent::kineticFlux(int begin, int end) const {
    // (1/(V h)) sum_i m v_iz int_0^h v_ix(t) dt over the coming streaming step; v_x jumps by -+ rate Lz when the
    // particle crosses the Lees–Edwards boundary (dropping the jump would bias eta_kin by -n kT h/(2 a^3)).
    const double J = le.velocityJump(box), Lz = box.L[2], h = settings.h;
    double sum = 0;
    for (int i = begin; i < end; i++) {
        const double z = solvent.z[i], vz = solvent.vz[i], zEnd = z + vz * h;
        double integral = solvent.vx[i] * h;
        if (zEnd >= Lz)
            integral -= J * (h - (Lz - z) / vz);
        else if (zEnd < 0.0)
            integral += J * (h + z / vz);
        sum += vz * integral;
    }
    return settings.mass * sum / (box.L[0] * box.L[1] * box.L[2] * h);
}

long long MPCDSolvent::shearStress(double& kinetic, double& collisional) const {
    kinetic = stressSteps > 0 ? stressKinetic / stressSteps : 0.0;
    collisional = stressSteps > 0 ? stressCollisional / stressSteps : 0.0;
    return stressSteps;
}

void MPCDSolvent::resetShearStress() {
    stressKinetic = stressCollisional = 0;
    stressSteps = 0;
}

std::vector<double> MPCDSolvent::inUserOrder(const std::vector<double>& a, const std::vector<double>& b,
                                             const std::vector<double>& c) const {
    std::vector<double> r(3 * solvent.size());
    for (int i = 0; i < solvent.size(); i++) {
        r[3 * ids[i]] = a[i];
        r[3 * ids[i] + 1] = b[i];
        r[3 * ids[i] + 2] = c[i];
    }
    return r;
}

std::vector<double> MPCDSolvent::getPositions() const {
    return inUserOrder(solvent.x, solvent.y, solvent.z);
}

std::vector<double> MPCDSolvent::getVelocities() const {
    return inUserOrder(solvent.vx, solvent.vy, solvent.vz);
}

void MPCDSolvent::setPositions(const std::vector<double>& r) {
    if (r.size() % 3 != 0)
        fail("solvent positions must have 3 numbers per particle, got " + std::to_string(r.size()) + " numbers");
    const int n = (int) (r.size() / 3);
    mpcd::ParticleStorage s;
    s.uniformMass = settings.mass;
    s.resize(n);
    const double offset = le.offset(box, time), jump = le.velocityJump(box);
    for (int i = 0; i < n; i++) {
        double x = r[3 * i], y = r[3 * i + 1], z = r[3 * i + 2], vx = 0;
        if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(z)))
            fail("solvent particle " + std::to_string(i) + " has a position that is not finite");
        mpcd::wrapParticle(box, offset, jump, x, y, z, vx);
        const double w[3] = {x, y, z};
        if (isOutside(w))
            fail("solvent particle " + std::to_string(i) + " is outside the walls");
        s.x[i] = x;
        s.y[i] = y;
        s.z[i] = z;
    }
    if (n == solvent.size()) {
        // Keep each particle's velocity: bring the stored velocities back to the user's order.
        for (int i = 0; i < n; i++) {
            s.vx[ids[i]] = solvent.vx[i];
            s.vy[ids[i]] = solvent.vy[i];
            s.vz[ids[i]] = solvent.vz[i];
        }
    }
    solvent = std::move(s);
    resetIds(ids, n);
    near.clear();
    nearGeneration++;
    cells.reserve(n);
}

void MPCDSolvent::setVelocities(const std::vector<double>& v) {
    if (v.size() != 3 * (size_t) solvent.size())
        fail("solvent velocities must have 3 numbers for each of the " + std::to_string(solvent.size()) +
             " solvent particles, got " + std::to_string(v.size()) + " numbers");
    for (int i = 0; i < solvent.size(); i++) {
        if (!(std::isfinite(v[3 * i]) && std::isfinite(v[3 * i + 1]) && std::isfinite(v[3 * i + 2])))
            fail("solvent particle " + std::to_string(i) + " has a velocity that is not finite");
        solvent.vx[i] = v[3 * ids[i]];
        solvent.vy[i] = v[3 * ids[i] + 1];
        solvent.vz[i] = v[3 * ids[i] + 2];
    }
}

double MPCDSolvent::kineticEnergy() const {
    double sum = 0;
    for (int i = 0; i < solvent.size(); i++)
        sum += solvent.vx[i] * solvent.vx[i] + solvent.vy[i] * solvent.vy[i] + solvent.vz[i] * solvent.vz[i];
    return 0.5 * settings.mass * sum;
}

void MPCDSolvent::writeCheckpoint(std::ostream& out) const {
    writeValue(out, CHECKPOINT_MAGIC);
    writeValue(out, (int64_t) 2); // version
    writeValue(out, collisions);
    writeValue(out, time);
    writeValue(out, le.shearRate);
    writeValue(out, le.originOffset);
    writeValue(out, le.originTime);
    writeArray(out, solvent.x);
    writeArray(out, solvent.y);
    writeArray(out, solvent.z);
    writeArray(out, solvent.vx);
    writeArray(out, solvent.vy);
    writeArray(out, solvent.vz);
    writeValue(out, (int64_t) ids.size());
    out.write(reinterpret_cast<const char*>(ids.data()), ids.size() * sizeof(int));
    writeValue(out, (int64_t) near.size());
    out.write(reinterpret_cast<const char*>(near.data()), near.size() * sizeof(int));
    writeValue(out, bulkTime);
    writeValue(out, nearTime);
    writeValue(out, veto.flipHeight);
    out.write(nearActive.data(), nearActive.size());
    writeArray(out, nearClearance);
    writeArray(out, nearPathSpeed);
}

void MPCDSolvent::readCheckpoint(std::istream& in) {
    int64_t magic, version;
    readValue(in, magic);
    if (magic != CHECKPOINT_MAGIC)
        fail("not an MPCDIntegrator checkpoint");
    readValue(in, version);
    if (version != 2)
        fail("unsupported checkpoint version " + std::to_string(version));
    readValue(in, collisions);
    readValue(in, time);
    readValue(in, le.shearRate);
    readValue(in, le.originOffset);
    readValue(in, le.originTime);
    mpcd::ParticleStorage s;
    s.uniformMass = settings.mass;
    readArray(in, s.x);
    readArray(in, s.y);
    readArray(in, s.z);
    readArray(in, s.vx);
    readArray(in, s.vy);
    readArray(in, s.vz);
    const size_t n = s.x.size();
    if (s.y.size() != n || s.z.size() != n || s.vx.size() != n || s.vy.size() != n || s.vz.size() != n)
        fail("the checkpoint is corrupt");
    int64_t numIds;
    readValue(in, numIds);
    if (numIds != (int64_t) n)
        fail("the checkpoint is corrupt");
    std::vector<int> newIds(n);
    in.read(reinterpret_cast<char*>(newIds.data()), n * sizeof(int));
    if (!in)
        fail("the checkpoint is truncated");
    int64_t numNear;
    readValue(in, numNear);
    if (numNear < 0 || numNear > (int64_t) n)
        fail("the checkpoint is corrupt");
    std::vector<int> newNear(numNear);
    in.read(reinterpret_cast<char*>(newNear.data()), numNear * sizeof(int));
    double newBulkTime;
    readValue(in, newBulkTime);
    if (!in)
        fail("the checkpoint is truncated");
    if (!(newBulkTime >= 0 && newBulkTime <= settings.h))
        fail("the checkpoint is corrupt");
    bulkTime = newBulkTime;
    readValue(in, nearTime);
    readValue(in, veto.flipHeight);
    nearActive.resize(numNear);
    in.read(nearActive.data(), numNear);
    readArray(in, nearClearance);
    readArray(in, nearPathSpeed);
    if (!in)
        fail("the checkpoint is truncated");
    if ((int64_t) nearClearance.size() != numNear || (int64_t) nearPathSpeed.size() != numNear)
        fail("the checkpoint is corrupt");
    numLazy = 0;
    for (char a : nearActive)
        numLazy += !a;
    veto.solvent = this;
    nearGeneration++;
    solvent = std::move(s);
    ids = std::move(newIds);
    near = std::move(newNear);
    cells.reserve((int) n);
}

bool MPCDSolvent::Veto::forbids(const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l) {
    if (solvent == nullptr || solvent->near.empty())
        return false;
    // The particles still waiting are where they were at bulkTime: bring them to the present.
    if (solvent->numLazy > 0 && solvent->nearTime > solvent->bulkTime)
        solvent->activateAll();
    if (!forbidden(i, j, k, l)) {
        // The new triangles lie in the tetrahedron: a waiting particle is now at least as far from the surface
        // as from the tetrahedron's bounding box.
        shortenClearances(i, j, k, l);
        // For the particles not chosen: the flip moves the surface from faces ijk, jil of the tetrahedron to faces
        // ikl, jlk, by at most its height, the distance between the lines ij and kl.
        const Vec3 n = (j - i).cross(l - k);
        const double length = std::sqrt(n.dot(n));
        double height;
        if (length > 1e-12 * (j - i).dot(j - i))
            height = std::abs((k - i).dot(n)) / length;
        else {
            const Vec3 u = (j - i) / std::sqrt((j - i).dot(j - i)), w = k - i;
            height = std::sqrt(std::max(0.0, w.dot(w) - w.dot(u) * w.dot(u)));
        }
        flipHeight = std::max(flipHeight, height);
        return false;
    }
    return true;
}

void MPCDSolvent::Veto::bin() {
    const mpcd::Box& box = solvent->box;
    const double a = solvent->settings.cellSize;
    for (int d = 0; d < 3; d++)
        n[d] = (int) std::lround(box.L[d] / a);
    auto cellOf = [&](double x, int d) {
        int c = (int) std::floor(x / a) % n[d];
        return c < 0 ? c + n[d] : c;
    };
    if (generation != solvent->nearGeneration) {
        // Bin the near particles (wrapped positions) into the collision cells.
        cellStart.assign(n[0] * n[1] * n[2] + 1, 0);
        std::vector<int> cell(solvent->near.size());
        for (size_t q = 0; q < solvent->near.size(); q++) {
            const int p = solvent->near[q];
            cell[q] = (cellOf(solvent->solvent.z[p], 2) * n[1] + cellOf(solvent->solvent.y[p], 1)) * n[0] +
                      cellOf(solvent->solvent.x[p], 0);
            cellStart[cell[q] + 1]++;
        }
        for (size_t c = 1; c < cellStart.size(); c++)
            cellStart[c] += cellStart[c - 1];
        cellParticles.resize(solvent->near.size());
        std::vector<int> cursor(cellStart.begin(), cellStart.end() - 1);
        for (size_t q = 0; q < solvent->near.size(); q++)
            cellParticles[cursor[cell[q]]++] = (int) q; // the near entry
        generation = solvent->nearGeneration;
    }
}

bool MPCDSolvent::Veto::forNearby(const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l, double reach,
                                  const std::function<bool(int, const Vec3&)>& visit) {
    bin();
    const mpcd::Box& box = solvent->box;
    const double a = solvent->settings.cellSize;
    Vec3 lo = i, hi = i;
    for (const Vec3& x : {j, k, l})
        for (int d = 0; d < 3; d++) {
            lo[d] = std::min(lo[d], x[d]);
            hi[d] = std::max(hi[d], x[d]);
        }
    const Vec3 centre = (i + j + k + l) * 0.25;
    for (int z = (int) std::floor((lo[2] - reach) / a); z <= (int) std::floor((hi[2] + reach) / a); z++)
        for (int y = (int) std::floor((lo[1] - reach) / a); y <= (int) std::floor((hi[1] + reach) / a); y++)
            for (int x = (int) std::floor((lo[0] - reach) / a); x <= (int) std::floor((hi[0] + reach) / a); x++) {
                const int c = (((z % n[2]) + n[2]) % n[2] * n[1] + ((y % n[1]) + n[1]) % n[1]) * n[0] + ((x % n[0]) + n[0]) % n[0];
                for (int s = cellStart[c]; s < cellStart[c + 1]; s++) {
                    const int q = cellParticles[s], p = solvent->near[q];
                    Vec3 r(solvent->solvent.x[p], solvent->solvent.y[p], solvent->solvent.z[p]);
                    for (int d = 0; d < 3; d++)
                        r[d] += box.L[d] * std::round((centre[d] - r[d]) * box.invL[d]); // image nearest the flip
                    if (visit(q, r))
                        return true;
                }
            }
    return false;
}

void MPCDSolvent::Veto::shortenClearances(const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l) {
    if (solvent->numLazy == 0)
        return;
    Vec3 lo = i, hi = i;
    for (const Vec3& x : {j, k, l})
        for (int d = 0; d < 3; d++) {
            lo[d] = std::min(lo[d], x[d]);
            hi[d] = std::max(hi[d], x[d]);
        }
    // Clearances are at most the margin: only particles that close to the box can change.
    forNearby(i, j, k, l, solvent->nearMargin, [&](int q, const Vec3& r) {
        if (!solvent->nearActive[q]) {
            double d2 = 0;
            for (int d = 0; d < 3; d++) {
                const double out = std::max({lo[d] - r[d], r[d] - hi[d], 0.0});
                d2 += out * out;
            }
            solvent->nearClearance[q] = std::min(solvent->nearClearance[q], std::sqrt(d2));
        }
        return false;
    });
}

bool MPCDSolvent::Veto::forbidden(const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l) {
    auto orient = [](const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) { return (b - a).cross(c - a).dot(d - a); };
    const double volume = orient(i, j, k, l);
    return forNearby(i, j, k, l, 0.0, [&](int, const Vec3& r) {
        // Inside the tetrahedron: on the same side of each face as the opposite vertex.
        const double s0 = orient(r, j, k, l), s1 = orient(i, r, k, l), s2 = orient(i, j, r, l), s3 = orient(i, j, k, r);
        return volume > 0 ? (s0 >= 0 && s1 >= 0 && s2 >= 0 && s3 >= 0) : (s0 <= 0 && s1 <= 0 && s2 <= 0 && s3 <= 0);
    });
}
