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
    /** One bounce's momentum for the vertices: vertex velocity c[k] changes by -J w[k] / m_c[k]. */
    struct Impulse {
        int corners[3];
        double weights[3];
        OpenMM::Vec3 J;
    };
    /** What one thread needs to search the triangles (which triangles it has tested for the current query). */
    struct Scratch {
        std::vector<int> stamp;
        int query = 0;
    };
    /**
     * Set the membrane for the coming streaming interval.
     *
     * @param corners   3 System particle indices per triangle (all membranes)
     * @param start     the System's positions at the start of the interval
     * @param end       the System's positions at its end
     * @param h         the interval (ps)
     * @param box       the periodic box lengths (nm)
     * @param cellSize  the size of the cells of the triangle grid (nm)
     * @param shearedZ  whether the z boundary is a Lees–Edwards one
     * Raises an OpenMMException if a membrane is too large for the box, or reaches a Lees–Edwards boundary.
     */
    void setSurface(const std::vector<int>& corners, const std::vector<OpenMM::Vec3>& start,
                    const std::vector<OpenMM::Vec3>& end, double h, const OpenMM::Vec3& box, double cellSize,
                    bool shearedZ = false);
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
     * Move a particle from p (at time t of the step, on entry) with velocity v over the rest of the step, up to
     * h, with bounces from the membrane, until it is past the last contact. On return p and v are the position
     * and velocity after the last bounce and t the time of it (unchanged if none); the caller streams the
     * remaining h - t on a straight line (walls apart). The momentum the
     * particle lost is appended to impulses, for the vertices (apply()); it does not change this step's path of
     * the triangles. Safe to call from several threads at once, each with its own scratch. Returns the number
     * of bounces.
     */
    int bounce(double* p, double* v, double& t, double mass, const std::vector<double>& vertexMasses,
               Scratch& scratch, std::vector<Impulse>& impulses) const;
    /** Give the impulses to the vertices' velocities (indexed by System particle), in order. */
    static void apply(const std::vector<Impulse>& impulses, std::vector<OpenMM::Vec3>& vertexVelocities,
                      const std::vector<double>& vertexMasses);

private:
    bool firstContact(const OpenMM::Vec3& p0, const OpenMM::Vec3& v, double tMin, int& triangle, double& time,
                      double* weights, Scratch& scratch) const;
    Scratch serialScratch; // for clearance()
    /** The grid cells (clipped to the grid) that the box [a, b] touches, inclusive ranges. */
    void cellRange(const OpenMM::Vec3& a, const OpenMM::Vec3& b, int& x0, int& x1, int& y0, int& y1, int& z0,
                   int& z1) const;
    std::vector<int> corners;
    std::vector<OpenMM::Vec3> a0, da; // vertex position at the interval's start and its velocity, per System particle
    double h = 0;
    OpenMM::Vec3 box, lo, hi, centre; // swept bounding box of the membrane, and its centre
    double cellSize = 1, inverseCell = 1;
    int nx = 0, ny = 0, nz = 0;
    std::vector<int> cellStart, cellTriangles; // triangles whose swept box touches each cell
    // Per triangle, for a quick rejection: its unit normal and plane offset at the step's start, and the
    // largest speed of its vertices.
    std::vector<OpenMM::Vec3> normal, centroid;
    std::vector<double> offset, vertexSpeed, radius;
};

} // namespace VesiclePlugin

#endif
