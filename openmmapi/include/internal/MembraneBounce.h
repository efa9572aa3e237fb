#ifndef VESICLE_MEMBRANE_BOUNCE_H_
#define VESICLE_MEMBRANE_BOUNCE_H_

#include "internal/Executor.h"
#include "openmm/Vec3.h"
#include <cmath>
#include <vector>

namespace VesiclePlugin {

/**
 * The geometry of the impermeable membrane for the MPCD solvent (docs/model.md section 4): where a solvent particle's
 * path meets a moving triangle, and how the path goes on.
 *
 * Over a streaming step of length h the vertices move linearly from their positions at its start to those at
 * its end. A solvent particle moving on the straight line p(t) = p0 + v t crosses a triangle when p(t) lies in the
 * triangle's moving plane, a root of the cubic [(b - a) x (c - a)] . (a - p) = 0 in t (as in Mirheo's mesh
 * bouncer), and inside it. At the first such contact the path is reflected relative to the contact point's
 * velocity along that linear motion (barycentric interpolation): v' = 2 v_wall - v, and goes on for the remaining
 * time. Every crossing of every triangle is found, so no particle can change sides of the surface.
 *
 * What the bounce does to the momenta and energies of the particle and the vertices is not decided here:
 * bounce() reports each contact (its triangle and barycentric weights), and MembraneCoupling turns the contacts
 * into two-body collisions with the vertices' actual velocities.
 *
 * Only particles whose path can reach the membrane's bounding box are tested, against the triangles of the
 * grid cells their path covers: the cost scales with the membrane, not with the box. Positions are compared
 * in the membrane's frame (each particle's periodic image nearest the membrane's centre).
 */
class MembraneBounce {
public:
    /** One contact of a particle with a triangle: its corners (System particles) and barycentric weights. */
    struct Contact {
        int corners[3];
        double weights[3];
    };
    /** What one thread needs to search the triangles (which triangles it has tested for the current query). */
    struct Scratch {
        std::vector<int> stamp;
        int query = 0;
    };
    /**
     * Set the membrane for the coming streaming step.
     *
     * @param corners   3 System particle indices per triangle (all membranes)
     * @param start     the System's positions at the start of the step
     * @param end       the System's positions at its end
     * @param h         the step (ps)
     * @param box       the periodic box lengths (nm)
     * @param cellSize  the size of the cells of the triangle grid (nm)
     * @param shearedZ  whether the z boundary is a Lees–Edwards one
     * @param dilation  for mayHit() and clearance(): paths and caps up to this many cells long are tested in one
     *                  look-up (0: none)
     * @param threads   runs the work on its threads (nullptr or a small membrane: on the calling thread); the
     *                  result is the same on any number of threads
     * Raises an OpenMMException if a membrane is too large for the box, or reaches a Lees–Edwards boundary.
     */
    void setSurface(const std::vector<int>& corners, const std::vector<OpenMM::Vec3>& start,
                    const std::vector<OpenMM::Vec3>& end, double h, const OpenMM::Vec3& box, double cellSize,
                    bool shearedZ = false, int dilation = 1, Executor* threads = nullptr);
    /**
     * A lower bound on the distance (nm) from a particle at p0 (wrapped into the box) to every triangle at the
     * step's end, at most cap (the triangles farther away are not looked at): the distance to the nearest
     * triangle, less 1e-10 nm for rounding (the distances to the triangles' planes and bounding spheres, lower
     * bounds of it, skip most triangles). Thread-safe with its own scratch.
     * @param hint  if not null: on entry a triangle to measure first (e.g. the particle's nearest at its last
     *              look-up; any index, -1 for none), whose distance narrows the search; on return the nearest
     *              triangle found (-1 if none within cap). The result does not depend on the hint.
     */
    double clearance(const double* p0, double cap, Scratch& scratch, int* hint = nullptr) const;
    bool empty() const { return corners.empty(); }
    /**
     * How far (nm, at least 1: checkFits()) a point can be from the membrane's bounding box with a single periodic
     * image within that distance of it (the one that mayHit(), clearance() and bounce() look at; any other image, and
     * any path across a sheared z boundary, is at least this far from every triangle).
     */
    double uniqueReach() const { return uniqueReach_; }
    /**
     * Raise an OpenMMException if a membrane whose vertices span the box [lo, hi] is too large for the periodic
     * box (the solvent near it would meet its periodic image), or reaches a sheared (Lees–Edwards) z boundary.
     */
    static void checkFits(const OpenMM::Vec3& lo, const OpenMM::Vec3& hi, const OpenMM::Vec3& box, bool shearedZ);
    /**
     * Whether a particle at p0 (wrapped into the box) is within reach (nm) of the membrane's bounding box,
     * taking the periodic image nearest the membrane.
     */
    bool mayHit(const double* p0, double reach) const {
        if (corners.empty())
            return false;
        double x[3];
        for (int d = 0; d < 3; d++) {
            // The image of the particle nearest the membrane's centre.
            x[d] = p0[d] + imageShift(p0[d], centre[d], box[d], inverseBox[d]);
            if (x[d] < lo[d] - reach || x[d] > hi[d] + reach)
                return false;
        }
        return mayHitCells(x, reach);
    }
    /** floor(x) for |x| < 2^31, without a call into libm. */
    static int fastFloor(double x) {
        const int i = (int) x;
        return i - (x < i);
    }
    /** The multiple of L to add to x to bring it nearest to c (the periodic image of x nearest c). */
    static double imageShift(double x, double c, double L, double inverseL) {
        return -L * fastFloor((x - c) * inverseL + 0.5);
    }
    /**
     * Move a particle from p (at time t of the step, on entry) with velocity v over the rest of the step,
     * up to h, reflecting its path at every contact with the membrane (v' = 2 v_wall - v, the wall moving with
     * the vertices' linear motion), until it is past the last contact. On return p and v are the position and
     * velocity of the path after the last contact and t its time (unchanged if none); the caller streams the
     * remaining h - t on a straight line (walls apart). A particle that meets the membrane more often than the
     * search follows (squeezed between surfaces) rides with its last contact point to the step's end, on its side
     * of that triangle (t = h). Each contact is appended to contacts. Safe to call from
     * several threads at once, each with its own scratch. Returns the number of contacts.
     */
    int bounce(double* p, double* v, double& t, Scratch& scratch, std::vector<Contact>& contacts) const;

    // A triangle's record for distances (clearance(): each triangle at the step's end): its plane, bounding sphere
    // and edges, read together.
    struct Bound {
        OpenMM::Vec3 normal;
        double offset;
        OpenMM::Vec3 centroid;
        double radius;
        OpenMM::Vec3 a, ab, ac; // corner a and the edges to b and c
        double abab, abac, acac;
        /** The triangle (a, b, c): its plane (unit normal, offset; a zero normal if degenerate), bounding sphere, edges. */
        static Bound of(const OpenMM::Vec3& a, const OpenMM::Vec3& b, const OpenMM::Vec3& c);
        /**
         * The distance from x to the triangle, given its distance to the plane: the plane's where x projects
         * inside the triangle, else that to the nearest edge or corner (the regions of Ericson, Real-Time
         * Collision Detection, 5.1.5).
         */
        double distance(const OpenMM::Vec3& x, double plane) const {
            const OpenMM::Vec3 ap = x - a;
            const double d1 = ab.dot(ap), d2 = ac.dot(ap);
            if (d1 <= 0 && d2 <= 0)
                return std::sqrt(ap.dot(ap)); // corner a
            const double d3 = d1 - abab, d4 = d2 - abac; // (x - b) . ab, (x - b) . ac
            if (d3 >= 0 && d4 <= d3)
                return length(ap - ab); // corner b
            const double vc = d1 * d4 - d3 * d2;
            if (vc <= 0 && d1 >= 0 && d3 <= 0)
                return length(ap - ab * (d1 / (d1 - d3))); // edge ab
            const double d5 = d1 - abac, d6 = d2 - acac; // (x - c) . ab, (x - c) . ac
            if (d6 >= 0 && d5 <= d6)
                return length(ap - ac); // corner c
            const double vb = d5 * d2 - d1 * d6;
            if (vb <= 0 && d2 >= 0 && d6 <= 0)
                return length(ap - ac * (d2 / (d2 - d6))); // edge ac
            const double va = d3 * d6 - d5 * d4;
            if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
                return length(ap - ab - (ac - ab) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))); // edge bc
            return plane; // over the face
        }
        static double length(const OpenMM::Vec3& v) { return std::sqrt(v.dot(v)); }
    };

private:
    /** mayHit() for a point x inside the membrane's box widened by reach: whether a cell within reach has a triangle. */
    bool mayHitCells(const double* x, double reach) const;
    bool firstContact(const OpenMM::Vec3& p0, const OpenMM::Vec3& v, double tMin, int& triangle, double& time,
                      double* weights, Scratch& scratch) const;
    /**
     * visit(t) once for each triangle t listed in the grid cells that the box [a, b] touches (sameQuery: not for
     * those visited since the last call without it).
     */
    template <class F>
    void forEachTriangleIn(const OpenMM::Vec3& a, const OpenMM::Vec3& b, Scratch& scratch, F&& visit,
                           bool sameQuery = false) const;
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
    // within[k - 1][c]: whether a cell within k cells of c (along every axis) holds a triangle, k = 1 ... reachDilation
    std::vector<std::vector<char>> within;
    double inverseBox[3] = {1, 1, 1};
    double uniqueReach_ = INFINITY;
    // Per triangle, for the quick rejections (one record, read together): the box it sweeps in the step, its
    // unit normal and plane offset at the step's start, the largest speed of its vertices.
    struct Quick {
        OpenMM::Vec3 lo, hi, normal;
        double offset, speed;
    };
    std::vector<Quick> quick;
    std::vector<Bound> bound;
    // Scratch of setSurface: each thread's box of its triangles, the triangles' count up to each slab of z
    // layers, and the next free place in each cell's list.
    std::vector<OpenMM::Vec3> partLo, partHi;
    std::vector<int> slabTotal, fill;
    int reachDilation = 0;
};

} // namespace VesiclePlugin

#endif
