/*
 * Geometry.h -- confining geometries for MPCD streaming (HOOMD-blue style
 * value classes, cf. hoomd/mpcd/ParallelPlateGeometry.h).
 *
 * Each geometry is a tiny class with
 *   bool   isOutside(r)                 -- is the point outside the fluid region?
 *   double detectCollision(r, v, dt, g) -- advance (r, v) by at most dt under
 *          the constant acceleration g, r(t) = r + v t + g t^2/2, v(t) = v + g t.
 *          If the path reaches the wall at t* <= dt, the particle is left at
 *          the hit point r(t*) with the no-slip bounce-back v -> -v(t*), and
 *          the time remaining dt - t* is returned; otherwise the particle is
 *          advanced by dt and 0 is returned. (Unlike HOOMD, which takes the
 *          already-streamed end point and backs it up, the test here is forward
 *          from the start point: with an acceleration a path can leave and
 *          re-enter within one step, which an end-point test would miss.)
 *   bool   cellCut(lo, a)               -- does the cube [lo, lo + a)^3 contain
 *          both fluid and wall (a cell that gets Lamura virtual particles)?
 *   void   clampInside(r)               -- put a point that round-off left
 *          outside back onto the wall (used only as a safety net).
 *   double imageDepth(a), bool wallImage(r, depth, img, massFactor),
 *          void checkImageBox(a)       -- the bounce-back image of a point near
 *          the wall, for the wall-image virtual particles (WallImages.h).
 * and insideFraction(geom, lo, a) (below) gives the fluid volume fraction of a
 * cell (exact for Bulk and Slit, midpoint quadrature for Cylinder).
 *
 * No-slip walls: bounce-back v -> -v at the wall (docs/model.md section 5;
 * A. Lamura et al., EPL 56, 319 (2001)); together with the virtual particles
 * in cut cells (SRDCollision.h) it gives no slip at the wall.
 *
 * Geometries (box positions in [0, L)):
 *  - Bulk:     no walls.
 *  - Slit:     two plates normal to z at z = Lz/2 -+ H; fluid |z - Lz/2| <= H.
 *              Any acceleration is allowed (the hit time is a root of a quadratic).
 *              Requires H <= (Lz - a)/2 so no collision cell (edge a) reaches
 *              fluid on both sides of the periodic z boundary.
 *  - Cylinder: radius R about the axis (Lx/2, Ly/2, z), periodic along z;
 *              fluid (x - Lx/2)^2 + (y - Ly/2)^2 <= R^2. The acceleration must
 *              be along the axis (g_x = g_y = 0: the radial motion is then a
 *              straight line and the hit time a root of a quadratic).
 *              Requires R <= (min(Lx, Ly) - a)/2.
 * The wall is at rest (a moving wall would bounce to 2 v_wall - v).
 */
#ifndef VESICLE_MPCD_GEOMETRY_H_
#define VESICLE_MPCD_GEOMETRY_H_

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "LeesEdwards.h"

namespace VesiclePlugin {
namespace mpcd {

namespace detail {
constexpr double kInf = std::numeric_limits<double>::infinity();
/** Relative pull-in applied to points put onto a wall, so they test inside. */
constexpr double kWallPullIn = 4e-15;

/**
 * Earliest t >= 0 at which f(t) = A t^2 + B t + C changes from <= 0 to > 0,
 * given f(0) = C <= 0 (a C > 0 from round-off is treated as 0). +inf if never.
 */
inline double firstCrossing(double A, double B, double C) {
    if (C > 0.0) C = 0.0;
    if (A == 0.0) return (B > 0.0) ? -C / B : kInf;
    const double disc = B * B - 4.0 * A * C;
    if (disc < 0.0) return kInf;  // only for A < 0: the maximum stays below 0
    const double s = std::sqrt(disc);
    const double q = -0.5 * (B + std::copysign(s, B));  // numerically stable roots
    if (q == 0.0) return (A > 0.0) ? 0.0 : kInf;         // B = C = 0: double root at 0
    const double r1 = q / A, r2 = C / q;
    const double lo = std::min(r1, r2), hi = std::max(r1, r2);
    if (A > 0.0) return std::max(hi, 0.0);  // roots straddle 0 (C/A <= 0): up-crossing at hi
    // A < 0: the up-crossing is the smaller root, if it is ahead
    return (lo >= 0.0 && B > 0.0) ? lo : ((C == 0.0 && B > 0.0) ? 0.0 : kInf);
}

/**
 * Area of {X <= x, Y <= y} inside the disk X^2 + Y^2 <= R^2: integral over
 * t in [-R, x] of the length of {Y <= y} on the chord at X = t, with the
 * primitive S(t) = (t sqrt(R^2 - t^2) + R^2 asin(t / R)) / 2 of the half chord.
 */
inline double diskQuadrantArea(double R, double x, double y) {
    const double xc = std::min(std::max(x, -R), R);
    auto S = [R](double t) { return 0.5 * (t * std::sqrt(std::max(0.0, R * R - t * t)) + R * R * std::asin(t / R)); };
    if (y >= R) return 2.0 * (S(xc) - S(-R));
    if (y <= -R) return 0.0;
    const double w = std::sqrt(R * R - y * y);  // the line Y = y cuts the circle at X = -+w
    double A = 0.0;
    // |t| > w: the whole chord is below y (y > 0) or above it (y < 0)
    auto outer = [&](double t0, double t1) { if (t1 > t0 && y > 0.0) A += 2.0 * (S(t1) - S(t0)); };
    // |t| < w: the chord from -s(t) up to y
    auto inner = [&](double t0, double t1) { if (t1 > t0) A += y * (t1 - t0) + S(t1) - S(t0); };
    outer(-R, std::min(xc, -w));
    inner(-w, std::min(xc, w));
    outer(w, xc);
    return A;
}

/** Area of the disk of radius R about the origin inside the rectangle [x0, x1] x [y0, y1]. */
inline double diskRectangleArea(double R, double x0, double x1, double y0, double y1) {
    return diskQuadrantArea(R, x1, y1) - diskQuadrantArea(R, x0, y1) - diskQuadrantArea(R, x1, y0) +
           diskQuadrantArea(R, x0, y0);
}

/** Minimum-image difference of coordinate u from centre c in a period L. */
inline double minImage(double u, double c, double L) {
    double d = u - c;
    d -= L * std::floor(d / L + 0.5);
    return d;
}
}  // namespace detail

/** No walls. */
class Bulk {
public:
    static constexpr bool hasWalls = false;
    bool isOutside(const double*) const { return false; }
    double detectCollision(double* r, double* v, double dt, const double* g) const {
        for (int d = 0; d < 3; d++) {
            r[d] += (v[d] + 0.5 * g[d] * dt) * dt;
            v[d] += g[d] * dt;
        }
        return 0.0;
    }
    bool cellCut(const double*, double) const { return false; }
    void clampInside(double*) const {}
    double imageDepth(double) const { return 0.0; }
    bool wallImage(const double*, double, double*, double&) const { return false; }
    void checkImageBox(double) const {}
    double exactInsideFraction(const double*, double, bool& exact) const {
        exact = true;
        return 1.0;
    }
};

/** Parallel plates normal to z at z = Lz/2 -+ H (no-slip, at rest). */
class Slit {
public:
    static constexpr bool hasWalls = true;
    Slit(const Box& box, double H) : box_(box), zc_(0.5 * box.L[2]), H_(H) {
        if (!(H > 0.0)) throw std::invalid_argument("Slit: half-width must be positive");
    }
    double halfWidth() const { return H_; }
    double centre() const { return zc_; }

    bool isOutside(const double* r) const { return std::fabs(r[2] - zc_) > H_; }

    double detectCollision(double* r, double* v, double dt, const double* g) const {
        const double s = r[2] - zc_;
        const double tTop = detail::firstCrossing(0.5 * g[2], v[2], s - H_);
        const double tBot = detail::firstCrossing(-0.5 * g[2], -v[2], -H_ - s);
        const double t = std::min(tTop, tBot);
        if (t > dt) {
            for (int d = 0; d < 3; d++) {
                r[d] += (v[d] + 0.5 * g[d] * dt) * dt;
                v[d] += g[d] * dt;
            }
            return 0.0;
        }
        for (int d = 0; d < 3; d++) {
            r[d] += (v[d] + 0.5 * g[d] * t) * t;
            v[d] = -(v[d] + g[d] * t);  // no-slip bounce-back
        }
        const double wall = H_ * (1.0 - detail::kWallPullIn);
        r[2] = zc_ + (tTop <= tBot ? wall : -wall);
        return dt - t;
    }

    bool cellCut(const double* lo, double a) const {
        const double dz = detail::minImage(lo[2] + 0.5 * a, zc_, box_.L[2]);
        const double zlo = dz - 0.5 * a, zhi = dz + 0.5 * a;
        return (zlo < H_ && zhi > H_) || (zlo < -H_ && zhi > -H_);
    }

    /** Largest distance from the wall of the outside part of a cut cell (edge a). */
    double imageDepth(double a) const { return a; }

    /**
     * Bounce-back image (see WallImages.h): a point within `depth` of a plate is
     * mirrored through it (z -> 2 (zc -+ H) - z, wrapped into the box); the
     * image carries the same mass (massFactor 1). False if farther from the walls.
     */
    bool wallImage(const double* r, double depth, double* img, double& massFactor) const {
        const double s = r[2] - zc_;
        const double d = H_ - std::fabs(s);
        if (!(d < depth)) return false;
        img[0] = r[0];
        img[1] = r[1];
        double z = zc_ + std::copysign(H_ + d, s);
        z -= box_.L[2] * std::floor(z * box_.invL[2]);
        img[2] = z;
        massFactor = 1.0;
        return true;
    }
    /** Images must not reach a cell holding fluid of the other plate: H + a <= Lz / 2. */
    void checkImageBox(double a) const {
        if (H_ + imageDepth(a) > 0.5 * box_.L[2])
            throw std::invalid_argument("Slit: wall images need H + a <= Lz / 2");
    }

    void clampInside(double* r) const {
        const double s = r[2] - zc_;
        const double wall = H_ * (1.0 - detail::kWallPullIn);
        if (s > wall) r[2] = zc_ + wall;
        if (s < -wall) r[2] = zc_ - wall;
    }

    double exactInsideFraction(const double* lo, double a, bool& exact) const {
        exact = true;
        const double dz = detail::minImage(lo[2] + 0.5 * a, zc_, box_.L[2]);
        const double zlo = std::max(dz - 0.5 * a, -H_), zhi = std::min(dz + 0.5 * a, H_);
        return std::max(0.0, zhi - zlo) / a;
    }

private:
    Box box_;
    double zc_, H_;
};

/** Cylinder of radius R along z through (Lx/2, Ly/2) (no-slip, at rest). */
class Cylinder {
public:
    static constexpr bool hasWalls = true;
    Cylinder(const Box& box, double R) : box_(box), cx_(0.5 * box.L[0]), cy_(0.5 * box.L[1]), R_(R) {
        if (!(R > 0.0)) throw std::invalid_argument("Cylinder: radius must be positive");
    }
    double radius() const { return R_; }
    double centreX() const { return cx_; }
    double centreY() const { return cy_; }

    bool isOutside(const double* r) const {
        const double px = r[0] - cx_, py = r[1] - cy_;
        return px * px + py * py > R_ * R_;
    }

    /** g[0], g[1] must be zero (acceleration along the axis only). */
    double detectCollision(double* r, double* v, double dt, const double* g) const {
        const double px = r[0] - cx_, py = r[1] - cy_;
        const double A = v[0] * v[0] + v[1] * v[1];
        double t = detail::kInf;
        if (A > 0.0) {
            // |p + v t|^2 = R^2  <=>  A t^2 + 2 B t + C = 0
            const double B = px * v[0] + py * v[1];
            const double C = px * px + py * py - R_ * R_;
            const double disc = std::max(0.0, B * B - A * C);
            const double s = std::sqrt(disc);
            t = (B > 0.0) ? -C / (B + s) : (s - B) / A;  // the exit root, stable form
            t = std::max(t, 0.0);
        }
        if (t > dt) {
            r[0] += v[0] * dt;
            r[1] += v[1] * dt;
            r[2] += (v[2] + 0.5 * g[2] * dt) * dt;
            v[2] += g[2] * dt;
            return 0.0;
        }
        r[0] += v[0] * t;
        r[1] += v[1] * t;
        r[2] += (v[2] + 0.5 * g[2] * t) * t;
        v[0] = -v[0];
        v[1] = -v[1];
        v[2] = -(v[2] + g[2] * t);
        putOnWall(r);
        return dt - t;
    }

    bool cellCut(const double* lo, double a) const {
        // distance range from the axis to the square [lo, lo + a)^2 (xy)
        const double dx = detail::minImage(lo[0] + 0.5 * a, cx_, box_.L[0]);
        const double dy = detail::minImage(lo[1] + 0.5 * a, cy_, box_.L[1]);
        const double h = 0.5 * a;
        const double nx = std::max(0.0, std::fabs(dx) - h), ny = std::max(0.0, std::fabs(dy) - h);
        const double fx = std::fabs(dx) + h, fy = std::fabs(dy) + h;
        const double rmin2 = nx * nx + ny * ny, rmax2 = fx * fx + fy * fy;
        return rmin2 < R_ * R_ && rmax2 > R_ * R_;
    }

    void clampInside(double* r) const {
        if (isOutside(r)) putOnWall(r);
    }

    /** The outside part of a cut cell reaches at most the xy diagonal sqrt(2) a beyond the wall. */
    double imageDepth(double a) const { return std::sqrt(2.0) * a; }

    /**
     * Bounce-back image (see WallImages.h): a point at radius r > R - depth is
     * mirrored through the wall along its radius, r -> 2R - r (same angle and
     * z). The map squeezes the area element by r / r', so the image gets the
     * mass factor r' / r: the images then fill the outside shell at the fluid's
     * mass density. False if farther from the wall.
     */
    bool wallImage(const double* r, double depth, double* img, double& massFactor) const {
        const double px = r[0] - cx_, py = r[1] - cy_;
        const double rr = std::sqrt(px * px + py * py);
        const double d = R_ - rr;
        if (!(d < depth) || rr == 0.0) return false;
        const double ri = R_ + std::max(d, 0.0);
        const double f = ri / rr;
        img[0] = cx_ + px * f;
        img[1] = cy_ + py * f;
        img[2] = r[2];
        massFactor = f;
        return true;
    }
    /** Images stay inside the box and away from cut cells across the periodic edge. */
    void checkImageBox(double a) const {
        if (R_ + imageDepth(a) > 0.5 * std::min(box_.L[0], box_.L[1]) || R_ <= imageDepth(a))
            throw std::invalid_argument("Cylinder: wall images need sqrt(2) a < R <= min(Lx, Ly) / 2 - sqrt(2) a");
    }

    /** Exact: area of the disk cut out of the cell's xy square, over a^2 (z plays no role). */
    double exactInsideFraction(const double* lo, double a, bool& exact) const {
        exact = true;
        const double dx = detail::minImage(lo[0] + 0.5 * a, cx_, box_.L[0]);
        const double dy = detail::minImage(lo[1] + 0.5 * a, cy_, box_.L[1]);
        const double h = 0.5 * a;
        if (!cellCut(lo, a)) {  // exactly 0 or 1 (no round-off from the area differences)
            const double nx = std::max(0.0, std::fabs(dx) - h), ny = std::max(0.0, std::fabs(dy) - h);
            return (nx * nx + ny * ny < R_ * R_) ? 1.0 : 0.0;
        }
        return detail::diskRectangleArea(R_, dx - h, dx + h, dy - h, dy + h) / (a * a);
    }

private:
    void putOnWall(double* r) const {
        const double px = r[0] - cx_, py = r[1] - cy_;
        const double p = std::sqrt(px * px + py * py);
        if (p == 0.0) return;
        const double f = R_ * (1.0 - detail::kWallPullIn) / p;
        r[0] = cx_ + px * f;
        r[1] = cy_ + py * f;
    }
    Box box_;
    double cx_, cy_, R_;
};

/**
 * Fluid volume fraction of the cell [lo, lo + a)^3: exact where the geometry
 * knows it, else midpoint quadrature on nsub^3 points (error ~ 1/nsub^2 for a
 * smooth wall). Positions of the quadrature points are wrapped into the box.
 */
template <class Geometry>
double insideFraction(const Geometry& geom, const Box& box, const double* lo, double a, int nsub = 16) {
    bool exact = false;
    const double f = geom.exactInsideFraction(lo, a, exact);
    if (exact) return f;
    int inside = 0;
    for (int i = 0; i < nsub; i++)
        for (int j = 0; j < nsub; j++)
            for (int k = 0; k < nsub; k++) {
                double r[3] = {lo[0] + (i + 0.5) * a / nsub, lo[1] + (j + 0.5) * a / nsub,
                               lo[2] + (k + 0.5) * a / nsub};
                for (int d = 0; d < 3; d++) r[d] -= box.L[d] * std::floor(r[d] * box.invL[d]);
                inside += geom.isOutside(r) ? 0 : 1;
            }
    return double(inside) / (nsub * nsub * nsub);
}

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
