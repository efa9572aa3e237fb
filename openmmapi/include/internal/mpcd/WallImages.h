/*
 * WallImages.h -- virtual particles at no-slip walls as bounce-back images of
 * the real particles (the default wall scheme, SRDParameters::wallScheme).
 *
 * Why (measured: docs/validation.md, "The solvent"): the Lamura virtual
 * particles of docs/model.md section 5 (momentum drawn with the wall's mean
 * velocity, zero) leave a slip length of
 * about 0.15-0.2 a at n = 10, alpha = 130 deg, h = 0.1, whatever their number
 * (n - N_c or n times the outside volume, HOOMD style). In this
 * collision-dominated regime (eta_coll / eta = 0.94) the wall acts almost only
 * through the cut cells, and a cell cut by the wall only gives the right
 * momentum flux if its outside part holds the fluid's continuation through the
 * wall. For a no-slip wall at rest that continuation is odd: bounce-back
 * (v -> -v at the wall) is exactly the statement that the fluid beyond the wall
 * is the mirror image of the fluid in front of it with reversed velocities.
 * Zero-velocity virtual particles are faster than that odd continuation
 * (which is -v(d) at depth d), so the wall drags too little: a simple
 * relaxation model of the collisional flux gives a slip length a/4 for them
 * and 0 for the images. Bounce-back images reproduce that continuation, and
 * they carry exactly the thermal fluctuations of the fluid they mirror (a
 * particle and its image in the same cell cancel; no heat is added or removed).
 *
 * What: before each collision, every real particle within imageDepth(a) of the
 * wall (the deepest reach of a cut cell beyond it) gets an image at its mirror
 * point through the wall (Geometry::wallImage), velocity 2 v_wall - v = -v,
 * mass m times the geometry's area factor (1 for a plane, r'/r for the
 * cylinder, so the images have the fluid's mass density). The images are
 * binned with the same shifted grid and enter the cell mean of the cut cells
 * only; they are not rotated or thermostatted, and they are thrown away after
 * the collision. Cells holding images are the "virtual" cells of
 * CollisionStats (not thermostatted, momentum change counted as wall momentum).
 *
 * Cost: one pass over the particles plus the binning of the images, a fraction
 * ~ imageDepth / (wall distance) of the particles (2 sqrt(2) / R for a cylinder).
 */
#ifndef VESICLE_MPCD_WALLIMAGES_H_
#define VESICLE_MPCD_WALLIMAGES_H_

#include "Geometry.h"
#include "Particles.h"

namespace VesiclePlugin {
namespace mpcd {

/**
 * Fill `out` with the bounce-back images of the particles [0, p.count) of p that
 * lie within geom.imageDepth(a) of the wall (wall at rest). out.mass gets
 * per-image masses. Returns the number of images. Reuses out's capacity.
 */
template <class Geometry>
int buildWallImages(const Geometry& geom, double a, const ParticleArrays& p, ParticleStorage& out) {
    const double depth = geom.imageDepth(a);
    out.x.clear(); out.y.clear(); out.z.clear();
    out.vx.clear(); out.vy.clear(); out.vz.clear();
    out.mass.clear();
    if (!Geometry::hasWalls) return 0;
    for (int i = 0; i < p.count; i++) {
        const double r[3] = {p.x[i], p.y[i], p.z[i]};
        double img[3], f;
        if (!geom.wallImage(r, depth, img, f)) continue;
        out.x.push_back(img[0]);
        out.y.push_back(img[1]);
        out.z.push_back(img[2]);
        out.vx.push_back(-p.vx[i]);
        out.vy.push_back(-p.vy[i]);
        out.vz.push_back(-p.vz[i]);
        out.mass.push_back(f * p.massOf(i));
    }
    return out.size();
}

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
