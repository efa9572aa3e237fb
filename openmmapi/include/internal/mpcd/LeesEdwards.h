/*
 * LeesEdwards.h -- the periodic box and Lees-Edwards sheared boundaries.
 *
 * Box: orthorhombic, positions wrapped into [0,Lx) x [0,Ly) x [0,Lz).
 *
 * Lees-Edwards (A. W. Lees, S. F. Edwards, J. Phys. C 5, 1921 (1972)); the
 * convention of docs/model.md section 5: flow x, gradient z, vorticity y, mean
 * flow v = (shearRate * (z - Lz/2), 0, 0) (zero at the box centre). The image
 * of the box above (z + Lz) is displaced in x by
 *     offset(t) = fmod(shearRate * Lz * t, Lx)   (taken in [0, Lx))
 * and moves with velocity +shearRate * Lz in x. Hence a particle that
 *   crosses z = Lz:  z -= Lz, x -= offset (mod Lx), vx -= shearRate * Lz;
 *   crosses z = 0:   z += Lz, x += offset (mod Lx), vx += shearRate * Lz.
 * With shearRate = 0 this is the ordinary periodic box.
 *
 * Units: lengths nm, time ps, shearRate 1/ps.
 */
#ifndef VESICLE_MPCD_LEESEDWARDS_H_
#define VESICLE_MPCD_LEESEDWARDS_H_

#include <cmath>

namespace VesiclePlugin {
namespace mpcd {

/** Orthorhombic periodic box with edge lengths L[0..2] (nm). */
struct Box {
    double L[3];
    double invL[3];
    Box() : Box(1.0, 1.0, 1.0) {}
    Box(double lx, double ly, double lz) : L{lx, ly, lz}, invL{1.0 / lx, 1.0 / ly, 1.0 / lz} {}
};

/** Lees-Edwards shear: flow x, gradient z. shearRate in 1/ps (0 = plain periodic). */
struct LeesEdwards {
    double shearRate = 0.0;
    double originOffset = 0.0; ///< the offset at originTime, so that the rate can change during a run
    double originTime = 0.0;

    LeesEdwards() = default;
    explicit LeesEdwards(double rate) : shearRate(rate) {}

    /** x displacement of the image above (z + Lz) at time t, in [0, Lx). */
    double offset(const Box& box, double t) const {
        double d = std::fmod(originOffset + shearRate * box.L[2] * (t - originTime), box.L[0]);
        if (d < 0.0) d += box.L[0];
        return d;
    }
    /** Change the shear rate at time t, keeping the offset continuous. */
    void changeRate(const Box& box, double rate, double t) {
        originOffset = offset(box, t);
        originTime = t;
        shearRate = rate;
    }
    /** x velocity of the image above relative to the box: shearRate * Lz. */
    double velocityJump(const Box& box) const { return shearRate * box.L[2]; }
    /** Mean flow velocity at height z: shearRate * (z - Lz/2). */
    double meanVx(const Box& box, double z) const { return shearRate * (z - 0.5 * box.L[2]); }
};

/** Keep a wrapped coordinate strictly below L despite round-off (u in [-eps, L]). */
inline double clampBelow(double u, double L) {
    if (u >= L) return std::nextafter(L, 0.0);
    if (u < 0.0) return 0.0;
    return u;
}

/**
 * Wrap one particle into the box, applying the Lees-Edwards shift for every
 * crossing of z (any number of box lengths; normally at most one).
 * offset = LeesEdwards::offset(box, t), jump = LeesEdwards::velocityJump(box).
 */
inline void wrapParticle(const Box& box, double offset, double jump, double& x, double& y, double& z,
                         double& vx) {
    const double nz = std::floor(z * box.invL[2]);
    if (nz != 0.0) {
        z -= nz * box.L[2];
        x -= nz * offset;
        vx -= nz * jump;
        z = clampBelow(z, box.L[2]);
    }
    const double nx = std::floor(x * box.invL[0]);
    if (nx != 0.0) x = clampBelow(x - nx * box.L[0], box.L[0]);
    const double ny = std::floor(y * box.invL[1]);
    if (ny != 0.0) y = clampBelow(y - ny * box.L[1], box.L[1]);
}

/** Wrap particles [begin, end) (separate x, y, z, vx arrays) at time t. */
inline void wrapRange(const Box& box, const LeesEdwards& le, double t, double* x, double* y, double* z,
                      double* vx, int begin, int end) {
    const double off = le.offset(box, t);
    const double jump = le.velocityJump(box);
    for (int i = begin; i < end; i++) wrapParticle(box, off, jump, x[i], y[i], z[i], vx[i]);
}

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
