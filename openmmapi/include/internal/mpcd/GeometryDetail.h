/*
 * GeometryDetail.h -- the small geometric helpers the confining geometries share (hit times, areas of a
 * disk cut by rectangles, minimum images).
 */
#ifndef VESICLE_MPCD_GEOMETRY_DETAIL_H_
#define VESICLE_MPCD_GEOMETRY_DETAIL_H_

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

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
