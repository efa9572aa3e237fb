/*
 * Streaming.h -- the MPCD streaming step in a confining geometry.
 *
 * Physics (docs/model.md sections 3 and 5): between collisions every solvent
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

#include <algorithm>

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

namespace detail {
/**
 * r += v h for n values; returns whether every new r * invL lies in [0, 1). Four independent minima and maxima
 * (the compiler keeps them in vector registers), so the check does not wait on one min/max chain.
 */
inline bool moveStraight(double* __restrict r, const double* __restrict v, double h, double invL, int n) {
    double lo[4] = {0.0, 0.0, 0.0, 0.0}, hi[4] = {0.0, 0.0, 0.0, 0.0};
    int i = 0;
    for (; i + 4 <= n; i += 4)
        for (int k = 0; k < 4; k++) {
            const double x = r[i + k] + v[i + k] * h;
            r[i + k] = x;
            const double q = x * invL;
            lo[k] = q < lo[k] ? q : lo[k];
            hi[k] = q > hi[k] ? q : hi[k];
        }
    for (; i < n; i++) {
        const double x = r[i] + v[i] * h;
        r[i] = x;
        const double q = x * invL;
        lo[0] = q < lo[0] ? q : lo[0];
        hi[0] = q > hi[0] ? q : hi[0];
    }
    const double l = std::min(std::min(lo[0], lo[1]), std::min(lo[2], lo[3]));
    const double u = std::max(std::max(hi[0], hi[1]), std::max(hi[2], hi[3]));
    return l >= 0.0 && u < 1.0;
}
}  // namespace detail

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
        // Fast path: straight lines in a periodic (possibly sheared) box. First the moves of a block (loops the
        // compiler vectorizes), then wrapParticle for the few that left the box: floor(r / L) != 0 exactly when
        // r * (1/L) is outside [0, 1), so the result is that of wrapParticle on every particle.
        constexpr int B = 256;
        for (int b = begin; b < end; b += B) {
            const int n = (b + B < end ? b + B : end) - b;
            const bool inX = detail::moveStraight(x + b, vx + b, h, box.invL[0], n);
            const bool inY = detail::moveStraight(y + b, vy + b, h, box.invL[1], n);
            const bool inZ = detail::moveStraight(z + b, vz + b, h, box.invL[2], n);
            if (inX && inY && inZ) continue;
            for (int i = b; i < b + n; i++) {
                const double qx = x[i] * box.invL[0], qy = y[i] * box.invL[1], qz = z[i] * box.invL[2];
                if (qx < 0.0 || qx >= 1.0 || qy < 0.0 || qy >= 1.0 || qz < 0.0 || qz >= 1.0)
                    wrapParticle(box, off, jump, x[i], y[i], z[i], vx[i]);
            }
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
