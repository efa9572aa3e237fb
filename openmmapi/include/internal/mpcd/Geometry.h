/*
 * Geometry.h -- confining geometries for MPCD streaming (HOOMD-blue style
 * value classes, cf. hoomd/mpcd/ParallelPlateGeometry.h), one header each:
 * BulkGeometry.h, SlitGeometry.h, CylinderGeometry.h; and insideFraction.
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

#include <cmath>

#include "BulkGeometry.h"
#include "CylinderGeometry.h"
#include "LeesEdwards.h"
#include "SlitGeometry.h"

namespace VesiclePlugin {
namespace mpcd {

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
