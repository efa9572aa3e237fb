#ifndef VESICLE_MEMBRANE_BOUNCE_H_
#define VESICLE_MEMBRANE_BOUNCE_H_

#include "openmm/Vec3.h"
#include <vector>

namespace VesiclePlugin {

/**
 * The impermeable membrane for the MPCD solvent (physics.md section 4).
 *
 * The solvent particles near a membrane stream with the MD sub-steps: over each step dt the vertices move
 * linearly from their positions before the step to those after it. A solvent particle moving on the straight line
 * p(t) = p0 + v t crosses a triangle when p(t) lies in the triangle's moving plane, a root of the cubic
 * [(b - a) x (c - a)] . (a - p) = 0 in t (as in Mirheo's mesh bouncer), and inside it. At the first such
 * contact the particle is bounced back relative to the local membrane velocity (barycentric interpolation of
 * the vertex velocities): v' = 2 v_wall - v; it streams on for the remaining time. The momentum change
 * m (v' - v) is taken from the three vertices with the barycentric weights, so momentum is conserved.
 * Vertices have finite mass (that of a solvent particle by default), so the reversal of the relative velocity
 * is done in the centre-of-mass frame of the particle and the contact point (effective mass
 * 1/sum_k w_k^2/m_k), which conserves energy too and is v' = 2 v_wall - v in the limit of heavy vertices.
 *
 * Only particles whose path can reach the membrane's bounding box are tested, against the triangles of the
 * grid cells their path covers: the cost scales with the membrane, not with the box. Positions are compared
 * in the membrane's frame (each particle's periodic image nearest the membrane's centre).
 */
class MembraneBounce {
public:
    /**
     * Set the membrane for the coming streaming interval.
     *
     * @param corners   3 System particle indices per triangle (all membranes)
     * @param start     the System's positions at the start of the interval
     * @param end       the System's positions at its end
     * @param h         the interval (ps)
     * @param box       the periodic box lengths (nm)
     * @param cellSize  the size of the cells of the triangle grid (nm)
     */
    void setSurface(const std::vector<int>& corners, const std::vector<OpenMM::Vec3>& start,
                    const std::vector<OpenMM::Vec3>& end, double h, const OpenMM::Vec3& box, double cellSize);
    bool empty() const { return corners.empty(); }
    /**
     * Whether a particle at p0 (wrapped into the box) is within reach (nm) of the membrane's bounding box,
     * taking the periodic image nearest the membrane.
     */
    bool mayHit(const double* p0, double reach) const;
    /**
     * A lower bound on the distance (nm) from a particle at p0 (wrapped into the box) to every triangle at the
     * interval's start, at most cap (the triangles farther away are not looked at): for each triangle, the
     * larger of the distance to its plane and to its bounding sphere.
     */
    double clearance(const double* p0, double cap);
    /**
     * Move a particle from p0 with velocity v over the interval's part [0, h] with bounces from the membrane,
     * until it is past the last contact. On return p and v are the position and velocity after the last
     * bounce, t the time of it (0 if none); the caller streams the remaining h - t as usual. Vertex velocities
     * (indexed by System particle) receive the momentum the particle lost. Returns the number of bounces.
     */
    int bounce(double* p, double* v, double& t, double mass, std::vector<OpenMM::Vec3>& vertexVelocities,
               const std::vector<double>& vertexMasses);

private:
    bool firstContact(const OpenMM::Vec3& p0, const OpenMM::Vec3& v, double tMin, int& triangle, double& time,
                      double* weights);
    std::vector<int> corners;
    std::vector<OpenMM::Vec3> a0, da; // vertex position at the interval's start and its velocity, per System particle
    double h = 0;
    OpenMM::Vec3 box, lo, hi, centre; // swept bounding box of the membrane, and its centre
    double cellSize = 1, inverseCell = 1;
    int nx = 0, ny = 0, nz = 0;
    std::vector<int> cellStart, cellTriangles; // triangles whose swept box touches each cell
    std::vector<int> stamp;                    // last query that tested each triangle
    // Per triangle, for a quick rejection: its unit normal and plane offset at the step's start, and the
    // largest speed of its vertices.
    std::vector<OpenMM::Vec3> normal, centroid;
    std::vector<double> offset, vertexSpeed, radius;
    int query = 0;
};

} // namespace VesiclePlugin

#endif
