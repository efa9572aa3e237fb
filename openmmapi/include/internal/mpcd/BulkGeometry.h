/*
 * BulkGeometry.h -- no walls: the periodic (or Lees-Edwards) box alone. The interface every geometry has is
 * described in Geometry.h.
 */
#ifndef VESICLE_MPCD_BULK_GEOMETRY_H_
#define VESICLE_MPCD_BULK_GEOMETRY_H_

#include "GeometryDetail.h"

namespace VesiclePlugin {
namespace mpcd {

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

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
