/*
 * Solver.h -- a minimal single-threaded MPCD driver that strings the pieces
 * together in the order of physics.md section 3:
 *     stream for h (walls, body force)  ->  wrap (Lees-Edwards at t + h)
 *     -> draw grid shift  ->  bin (CellList)  ->  [wall images, WallImages.h]
 *     ->  SRD collision  ->  step++.
 * It exists for tests, benchmarks and examples; the OpenMM kernels will call
 * the pieces directly (and split the ranges across threads).
 *
 * Everything random is a function of (seed, step) (CounterRNG), so the full
 * dynamic state is (step, time, positions, velocities): a checkpoint of those
 * restarts bit-identically. Initialisation draws positions uniformly in the
 * fluid region and velocities from the Maxwell-Boltzmann distribution
 * (variance kT/m per component), removes the mean momentum (periodic box only)
 * and adds the Lees-Edwards mean flow shearRate * (z - Lz/2).
 */
#ifndef VESICLE_MPCD_SOLVER_H_
#define VESICLE_MPCD_SOLVER_H_

#include <cmath>
#include <cstdint>
#include <vector>

#include "CellList.h"
#include "Geometry.h"
#include "LeesEdwards.h"
#include "Particles.h"
#include "Random.h"
#include "SRDCollision.h"
#include "Streaming.h"
#include "WallImages.h"

namespace VesiclePlugin {
namespace mpcd {

template <class Geometry>
class MPCDSolver {
public:
    struct Checkpoint {
        uint64_t step;
        double time;
        ParticleStorage particles;
    };

    MPCDSolver(const Box& box, const Geometry& geom, const LeesEdwards& le, const SRDParameters& srd,
               double cellSize, double h, uint64_t seed)
        : box_(box), geom_(geom), le_(le), srd_(srd), a_(cellSize), h_(h), seed_(seed) {
        cells_.setGrid(box, cellSize);
        data_.uniformMass = srd.solventMass;
        if (Geometry::hasWalls && srd.virtualDensity > 0 && srd.wallScheme == WallScheme::Images) {
            geom.checkImageBox(cellSize);
            imageCells_.setGrid(box, cellSize);
        }
    }

    /** Fill with `total` particles, uniform in the fluid, Maxwell-Boltzmann velocities. */
    void initialize(int total) {
        data_.resize(total);
        Xoshiro256ss rng(seed_ ^ 0x5DEECE66DULL);
        const double sig = std::sqrt(srd_.kT / srd_.solventMass);
        for (int i = 0; i < total; i++) {
            double r[3];
            do {
                for (int d = 0; d < 3; d++) r[d] = rng.uniform() * box_.L[d];
            } while (geom_.isOutside(r));
            data_.x[i] = r[0];
            data_.y[i] = r[1];
            data_.z[i] = r[2];
            data_.vx[i] = sig * rng.gaussian();
            data_.vy[i] = sig * rng.gaussian();
            data_.vz[i] = sig * rng.gaussian();
        }
        if (!Geometry::hasWalls && total > 0) {
            double m[3] = {0, 0, 0};
            for (int i = 0; i < total; i++) {
                m[0] += data_.vx[i];
                m[1] += data_.vy[i];
                m[2] += data_.vz[i];
            }
            for (int i = 0; i < total; i++) {
                data_.vx[i] -= m[0] / total;
                data_.vy[i] -= m[1] / total;
                data_.vz[i] -= m[2] / total;
            }
        }
        for (int i = 0; i < total; i++) data_.vx[i] += le_.meanVx(box_, data_.z[i]);
        cells_.reserve(total);
    }

    /** Body acceleration (nm/ps^2) applied during streaming; nullptr-equivalent if all zero. */
    void setAcceleration(double gx, double gy, double gz) {
        g_[0] = gx;
        g_[1] = gy;
        g_[2] = gz;
        haveG_ = (gx != 0.0 || gy != 0.0 || gz != 0.0);
    }
    /** Reorder the particle arrays by cell every `n` steps (0 = never). */
    void setSortInterval(int n) { sortEvery_ = n; }

    /** One MPCD step: stream h, wrap, shift, bin, collide. */
    void step(CollisionStats* stats = nullptr) {
        ParticleArrays p = data_.view();
        stream(geom_, box_, le_, time_ + h_, p, 0, p.count, h_, haveG_ ? g_ : nullptr, &streamStats_);
        time_ += h_;
        collideNow(stats);
    }

    /** Only the collision part of step() (shift, bin, collide, step++). */
    void collideNow(CollisionStats* stats = nullptr) {
        ParticleArrays p = data_.view();
        double shift[3];
        CellList::drawShift(seed_, step_, a_, shift);
        cells_.build(p, le_.offset(box_, time_), shift);
        if (sortEvery_ > 0 && step_ % uint64_t(sortEvery_) == 0) cells_.reorderParticles(p);
        const bool useImages =
            Geometry::hasWalls && srd_.virtualDensity > 0 && srd_.wallScheme == WallScheme::Images;
        ParticleArrays iv;
        if (useImages) {
            buildWallImages(geom_, a_, p, images_);
            iv = images_.view();
            imageCells_.build(iv, le_.offset(box_, time_), shift);
        }
        collide(srd_, geom_, le_, time_, cells_, p, nullptr, nullptr, seed_, step_, 0, cells_.numCells(), stats,
                useImages ? &imageCells_ : nullptr, useImages ? &iv : nullptr);
        step_++;
    }

    Checkpoint checkpoint() const { return Checkpoint{step_, time_, data_}; }
    void restore(const Checkpoint& c) {
        step_ = c.step;
        time_ = c.time;
        data_ = c.particles;
        cells_.reserve(data_.size());
    }

    ParticleStorage& particles() { return data_; }
    const ParticleStorage& particles() const { return data_; }
    const CellList& cells() const { return cells_; }
    const Box& box() const { return box_; }
    const Geometry& geometry() const { return geom_; }
    const LeesEdwards& leesEdwards() const { return le_; }
    const SRDParameters& srd() const { return srd_; }
    const StreamStats& streamStats() const { return streamStats_; }
    double time() const { return time_; }
    uint64_t stepCount() const { return step_; }
    double h() const { return h_; }

private:
    Box box_;
    Geometry geom_;
    LeesEdwards le_;
    SRDParameters srd_;
    double a_, h_;
    uint64_t seed_;
    uint64_t step_ = 0;
    double time_ = 0.0;
    double g_[3] = {0, 0, 0};
    bool haveG_ = false;
    int sortEvery_ = 0;
    ParticleStorage data_;
    CellList cells_;
    ParticleStorage images_;  ///< wall images (WallScheme::Images), rebuilt every collision
    CellList imageCells_;
    StreamStats streamStats_;
};

/** Sum of m v over a particle set. */
inline void totalMomentum(const ParticleStorage& s, double P[3]) {
    P[0] = P[1] = P[2] = 0;
    for (int i = 0; i < s.size(); i++) {
        const double m = s.mass.empty() ? s.uniformMass : s.mass[i];
        P[0] += m * s.vx[i];
        P[1] += m * s.vy[i];
        P[2] += m * s.vz[i];
    }
}

/** Sum of m v^2 / 2 over a particle set. */
inline double kineticEnergy(const ParticleStorage& s) {
    double K = 0;
    for (int i = 0; i < s.size(); i++) {
        const double m = s.mass.empty() ? s.uniformMass : s.mass[i];
        K += 0.5 * m * (s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] + s.vz[i] * s.vz[i]);
    }
    return K;
}

/** Viscosity of SRD with random shift (physics.md section 3; Kikuchi et al. JCP 119, 6388 (2003)). */
struct SRDTransport {
    static double E(double n) { return n - 1.0 + std::exp(-n); }
    static double etaKin(double n, double kT, double h, double a, double alpha) {
        return (n * kT * h / (a * a * a)) *
               (5.0 * n / (E(n) * (4.0 - 2.0 * std::cos(alpha) - 2.0 * std::cos(2.0 * alpha))) - 0.5);
    }
    static double etaColl(double n, double m, double h, double a, double alpha) {
        return (m / (18.0 * a * h)) * (1.0 - std::cos(alpha)) * E(n);
    }
    static double eta(double n, double kT, double m, double h, double a, double alpha) {
        return etaKin(n, kT, h, a, alpha) + etaColl(n, m, h, a, alpha);
    }
};

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
