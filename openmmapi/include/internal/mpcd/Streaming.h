/*
 * Streaming.h -- the MPCD streaming step in a confining geometry.
 *
 * Physics (physics.md sections 3 and 5): between collisions every solvent
 * particle moves ballistically for the collision time h under an optional
 * constant body acceleration g (force / mass), with the exact kinematics
 *     r(h) = r + v h + g h^2 / 2,   v(h) = v + g h.
 * When the path meets a wall, Geometry::detectCollision leaves it at the hit
 * point with the no-slip bounce-back v -> -v, and the particle streams on for
 * the remaining time; repeated bounces within one step are followed (up to
 * maxBounces, after which the rest of the step is dropped at the wall and the
 * event counted). Afterwards positions are wrapped into the periodic box with
 * the Lees-Edwards rule (LeesEdwards.h) at the time tEnd = t + h.
 * A final safety net puts any particle that round-off left outside back onto
 * the wall, so no particle is ever outside the geometry.
 *
 * The function processes the particle range [begin, end) and touches nothing
 * else: a caller may split the range across threads.
 */
#ifndef VESICLE_MPCD_STREAMING_H_
#define VESICLE_MPCD_STREAMING_H_

#include "Geometry.h"
#include "LeesEdwards.h"
#include "Particles.h"

namespace VesiclePlugin {
namespace mpcd {

struct StreamStats {
    long long bounces = 0;         ///< wall collisions
    long long truncated = 0;       ///< particles whose step hit maxBounces
    long long clamped = 0;         ///< particles put back by the safety net
};

/**
 * Stream particles [begin, end) of p for time h (ps) with body acceleration g
 * (nm/ps^2, may be nullptr for none), then wrap them (Lees-Edwards at tEnd).
 */
template <class Geometry>
void stream(const Geometry& geom, const Box& box, const LeesEdwards& le, double tEnd, ParticleArrays& p,
            int begin, int end, double h, const double* g = nullptr, StreamStats* stats = nullptr,
            int maxBounces = 64) {
    const double off = le.offset(box, tEnd);
    const double jump = le.velocityJump(box);
    double* __restrict x = p.x;
    double* __restrict y = p.y;
    double* __restrict z = p.z;
    double* __restrict vx = p.vx;
    double* __restrict vy = p.vy;
    double* __restrict vz = p.vz;
    if (!Geometry::hasWalls && g == nullptr) {
        // Fast path: straight lines in a periodic (possibly sheared) box.
        for (int i = begin; i < end; i++) {
            double xi = x[i] + vx[i] * h, yi = y[i] + vy[i] * h, zi = z[i] + vz[i] * h;
            double vxi = vx[i];
            wrapParticle(box, off, jump, xi, yi, zi, vxi);
            x[i] = xi;
            y[i] = yi;
            z[i] = zi;
            vx[i] = vxi;
        }
        return;
    }
    const double zero[3] = {0.0, 0.0, 0.0};
    const double* acc = g ? g : zero;
    long long nb = 0, ntr = 0, ncl = 0;
    for (int i = begin; i < end; i++) {
        double r[3] = {x[i], y[i], z[i]};
        double v[3] = {vx[i], vy[i], vz[i]};
        double rem = geom.detectCollision(r, v, h, acc);
        if (Geometry::hasWalls) {
            int k = 0;
            while (rem > 0.0) {
                nb++;
                if (++k >= maxBounces) {
                    ntr++;
                    break;
                }
                rem = geom.detectCollision(r, v, rem, acc);
            }
            if (geom.isOutside(r)) {
                geom.clampInside(r);
                ncl++;
            }
        }
        wrapParticle(box, off, jump, r[0], r[1], r[2], v[0]);
        x[i] = r[0];
        y[i] = r[1];
        z[i] = r[2];
        vx[i] = v[0];
        vy[i] = v[1];
        vz[i] = v[2];
    }
    if (stats) {
        stats->bounces += nb;
        stats->truncated += ntr;
        stats->clamped += ncl;
    }
}

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
