#ifndef VESICLE_MEMBRANE_COUPLING_H_
#define VESICLE_MEMBRANE_COUPLING_H_

#include "internal/Executor.h"
#include "internal/MPCDSolvent.h"
#include "internal/MembraneBounce.h"
#include "internal/MembraneCalculator.h"
#include "openmm/Vec3.h"
#include <algorithm>
#include <array>
#include <iosfwd>
#include <map>
#include <string>
#include <vector>

namespace VesiclePlugin {

/**
 * The coupling of the membranes and the MPCD solvent (docs/model.md section 4), apart from the collisions (where
 * the vertices are solutes like any other): the solvent cannot cross a membrane, and bond flips cannot carry
 * solvent across one. This is where a solvent particle bounces off a triangle (the contact geometry itself is
 * MembraneBounce).
 *
 * Near particles. At the start of a collision interval the particles whose path can reach a membrane before
 * the next collision (closer to a triangle than |v| h plus a margin for the membrane's own motion; the cell masks
 * of the membrane's grid pick the candidates) are chosen; all others stream freely with the bulk at the collision
 * (MPCDSolvent). Each near particle keeps a clearance, its distance to the surface (less a rounding margin) at the
 * time its position was last brought up to date, and waits (its position left where it was) while its path since then
 * plus the farthest any vertex has moved since then cannot cover that clearance. In an MD step only the near
 * particles that could meet the membrane are streamed (from where they waited to the step's start, then
 * through the step against the moving triangles), and their clearance is measured again at the step's end: the
 * particles streamed in a step are those within a few hundredths of a nm of the surface, not the whole layer
 * near it. The vertices' positions at every step since the particles were chosen are kept, so that "the
 * farthest any vertex has moved since then" is exact. If a vertex moves farther than the margin, or after
 * MAX_SNAPSHOTS MD steps (64: memory and the per-step update stay bounded for long collision intervals), the near
 * particles are chosen again.
 *
 * Bounces. Over an MD step the vertices move linearly from their positions before the step to those after its
 * drift; a near particle's straight path is tested against those moving triangles (every crossing is found,
 * so no particle changes sides) and reflected at each contact relative to the contact point. The contact is a
 * two-body elastic collision of the particle (mass m) with the contact point, of effective mass
 * M = 1 / sum_k w_k^2 / m_k (barycentric weights w_k, vertex masses m_k): J = -2 mu (v - sum_k w_k v_k) with
 * mu = m M / (m + M), the particle gains J and vertex k loses w_k J. The vertex velocities v_k are their
 * present ones, which for every vertex that felt no tether limit in the step are exactly the velocities it
 * drifted with, the triangle's velocity: the exchange conserves momentum and energy exactly and is consistent
 * with the geometry. (Streaming the near solvent once per collision interval instead, against the vertices'
 * mean motion over it, heated the vertices to 1.25 kT: the collisions a particle had were chosen by the mean
 * velocity, their impulse by the present one.) Contacts are applied one after another in the particles' order,
 * so the result does not depend on the number of threads.
 */
class OPENMM_EXPORT MembraneCoupling {
public:
    /**
     * At the start of a collision interval (the solvent all at its start): choose the near particles for it.
     * @param positions  the System's positions; corners: 3 System particles per triangle (all membranes)
     * @param sheared    whether the z boundary is a Lees–Edwards one (a membrane must keep away from it)
     */
    void beginInterval(MPCDSolvent& solvent, const std::vector<int>& corners, const std::vector<OpenMM::Vec3>& positions,
                       bool sheared, Executor& executor);
    /**
     * One MD step of length dt ending tEnd (ps) after the interval's start: the vertices moved linearly from
     * start to end; the near particles that can meet the membrane stream with it, bouncing; the vertices'
     * velocities take the impulses.
     */
    void streamStep(MPCDSolvent& solvent, const std::vector<OpenMM::Vec3>& start, const std::vector<OpenMM::Vec3>& end,
                    double dt, double tEnd, std::vector<OpenMM::Vec3>& velocities, const std::vector<double>& masses,
                    Executor& executor);
    /** The triangles changed (bond flips): the same vertices, other corners (none without solvent, as beginInterval). */
    void setCorners(const std::vector<int>& newCorners) {
        if (!vertices.empty())
            corners = newCorners;
    }
    /** The near particles that have streamed with the MD steps (storage indices): they are at the step's time. */
    const std::vector<int>& streamed(Executor& executor);
    /**
     * The two-body elastic collision of a solvent particle (mass, velocity u) with a triangle's contact point: the
     * point moves with sum_k w_k v_k and has the effective mass M = 1 / sum_k w_k^2 / m_k (massless vertices
     * excluded); J = -2 mu (u - sum_k w_k v_k), mu = m M / (m + M). The particle gains J (u += J / m), vertex k
     * loses w_k J (v_k -= w_k J / m_k): momentum and kinetic energy are conserved exactly, and, since the
     * contact point is sum_k w_k r_k, angular momentum too. Returns J.
     */
    static OpenMM::Vec3 exchange(OpenMM::Vec3& u, double mass, const MembraneBounce::Contact& contact,
                                 std::vector<OpenMM::Vec3>& velocities, const std::vector<double>& masses);
    /**
     * The near particles (storage indices) and the clearance each keeps: a lower bound on its distance (nm) from
     * every triangle, at the time its stored position is at (for tests).
     */
    void nearClearances(std::vector<int>& particles, std::vector<double>& clearances) const {
        particles = near;
        clearances = nearClearance;
    }
    /**
     * How far the flips allowed since the near particles were chosen may have moved the surface from where it was
     * then (nm), its vertices' motion aside (for tests).
     */
    double flipDisplacement() const { return flipHeight; }
    /**
     * A bound (nm) on how far flipping bond ij to kl moves the surface: every point of the new triangles (k, i, l),
     * (l, j, k) lies at most this far from the old ones (i, j, k), (j, i, l). It is the distance between a point
     * of segment ij and a point of segment kl (the two segments' distance where the search finds it; at least the
     * distance between the lines, equal to it when their nearest points lie on both segments).
     */
    static double flipDisplacementBound(const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k,
                                        const OpenMM::Vec3& l);
    /** The number of contacts of solvent particles with membranes so far. */
    long long numBounces() const { return bounces; }
    /** The veto for bond flips: a flip is forbidden when a solvent particle lies in the tetrahedron it sweeps. */
    FlipVeto& flipVeto(MPCDSolvent& solvent);
    void writeCheckpoint(std::ostream& stream) const;
    void readCheckpoint(std::istream& stream, int numSystemParticles);

private:
    /** Choose the near particles anew, elapsed (ps) into the interval (the others are brought to it). */
    void select(MPCDSolvent& solvent, const std::vector<OpenMM::Vec3>& positions, double elapsed, Executor& executor);
    /**
     * What a particle's speed may gain over the next `remaining` ps (nm/ps): its path over any time t <= remaining
     * is at most (|v| + this) t.
     */
    static double speedAllowance(const MPCDSolvent& solvent, double remaining);
    /** The error for a near particle whose path in one MD step may reach another periodic image of the membrane. */
    static std::string farPathMessage(double path, double unique);
    /** Bring near entry n to the latest snapshot's time (freely: it cannot have met the membrane). */
    void bringUp(MPCDSolvent& solvent, size_t n);
    /**
     * The end of near entry n's step (p: the solvent's arrays): into the box (Lees–Edwards offset and velocity
     * jump at the step's end), its clearance and speed bound from there, its snapshot the latest.
     */
    void finishStep(int n, const mpcd::ParticleArrays& p, const mpcd::Box& box, double offset, double leJump,
                    double allowance, int latest, MembraneBounce::Scratch& scratch);
    /** Append the vertices' positions (a System-indexed array) at time t as a snapshot; update reach. */
    void addSnapshot(const std::vector<OpenMM::Vec3>& positions, double t);
    MembraneBounce surface;
    std::vector<int> corners;
    bool sheared = false;
    MPCDSolvent* solvent_ = nullptr;
    // The near particles (storage indices, increasing), and for each: the snapshot at whose time its stored
    // position is (0: it waits with the bulk, at the solvent's streamedTime()), its clearance then and a bound on
    // its speed for the rest of the interval.
    std::vector<int> near, activeList;
    std::vector<int> nearSnapshot;
    std::vector<double> nearClearance, nearPathSpeed;
    // Per solvent particle (storage index): the triangle nearest to it at its last clearance look-up, where the
    // next look-up starts (a hint: it narrows the search, never changes the clearance; not checkpointed).
    std::vector<int> nearestTriangle;
    double nearTime = 0;        // the time of the latest snapshot (ps into the interval)
    double stepReachRate = 0, stepRemaining = 0; // streamStep(): for the clearances' caps (finishStep)
    // The membranes' vertices, their positions at the snapshots taken since the near particles were chosen (one
    // per MD step), and for each snapshot the farthest any vertex has been from it since.
    std::vector<int> vertices;
    std::vector<double> snapshotTime, reach, from;
    std::vector<OpenMM::Vec3> snapshotX; // vertices.size() per snapshot
    // How far the flips allowed since the near particles were chosen may have moved the surface from where it was
    // then, beside the vertices' motion (reach[0]) (addFlipBound).
    double flipHeight = 0;
    // The flips of the present time (addFlipBound): the triangles they made (System particles, sorted) with a
    // bound on each one's distance from the triangles before them (3 System particles each; those at each
    // vertex: CSR over `vertices`), flipHeight before them, and which time that is (the choices made, the
    // snapshots then). Not checkpointed: the flips after a checkpoint are at another time, where only
    // flipHeight counts.
    std::map<std::array<int, 3>, double> flipMade;
    std::vector<int> flipBefore, flipAroundStart, flipAround;
    std::vector<MembraneBounce::Bound> flipBeforeBound; // the triangles before, made when first needed
    double flipBase = 0;
    long long flipSelection = -1, flipSnapshots = -1, selections = 0;
    const std::vector<OpenMM::Vec3>* flipPositions = nullptr; // the System's positions at the flips
    /** Raise flipHeight for an allowed flip of bond ij to kl (particles: the System particles of i, j, k, l). */
    void addFlipBound(const int (&particles)[4], const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k,
                      const OpenMM::Vec3& l);
    /**
     * A bound on the distance of every point of a triangle (3 System particles) from the triangles before the
     * flips: at most `enough`, or a bound above it (the tighter the larger it is).
     */
    double gapToSurfaceBefore(const std::array<int, 3>& triangle, double enough);
    double reach0() const { return reach.empty() ? 0.0 : reach[0]; }
    /** The index of a System particle in `vertices`, or -1 if it is not one of them. */
    int vertexSlot(int particle) const {
        const auto at = std::lower_bound(vertices.begin(), vertices.end(), particle);
        return at != vertices.end() && *at == particle ? (int) (at - vertices.begin()) : -1;
    }
    long long generation = 0;   // counts the changes of the near particles' stored positions (for the veto)
    long long bounces = 0;
    /** Per thread of streamStep() and select(): its triangle search state, contacts and choices. */
    struct Work {
        MembraneBounce::Scratch scratch;
        std::vector<MembraneBounce::Contact> contacts;
        std::vector<int> contactParticle; // the solvent particle of each contact (storage index)
        std::vector<int> due;             // streamStep(): the near entries streamed in the step
        std::vector<int> contacted;       // streamStep(): those of them that met a triangle or a wall
        std::vector<int> candidates;      // select(), streamed(): the near particles of the thread's range
        bool moved = false;               // streamed(): whether one of them was behind the latest snapshot
        std::vector<double> clearances, speeds;
    };
    std::vector<Work> work;
    /**
     * fn(work[k], begin, end) for k = 0 .. numThreads-1, with [begin, end) the k-th of numThreads nearly equal
     * ranges of [0, n): on the executor's threads if n >= minForThreads, else inline on one. Returns numThreads
     * (the entries of work to join, in order, afterwards).
     */
    template <class F>
    int inRanges(Executor& executor, int n, int minForThreads, F&& fn) {
        Executor serial;
        Executor& run = n >= minForThreads ? executor : serial;
        const int numThreads = run.numThreads();
        if ((int) work.size() < numThreads)
            work.resize(numThreads);
        run.run([&](int k) {
            int begin, end;
            Executor::splitRange(n, numThreads, k, begin, end);
            fn(work[k], begin, end);
        });
        return numThreads;
    }
    struct Veto : FlipVeto {
        MembraneCoupling* coupling = nullptr;
        long long binnedGeneration = -1, upToDate = -1; // the generations binned, and brought to the present
        int n[3] = {1, 1, 1};
        std::vector<int> cellStart, cellParticles;
        bool forbids(const int (&particles)[4], const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k,
                     const OpenMM::Vec3& l) override;
        void beginFlips(const std::vector<OpenMM::Vec3>& positions) override;
        /** Bin the near particles into the collision cells (wrapped positions) if they moved since. */
        void bin();
        /**
         * visit(near entry, position: the image nearest the flip) for the near particles in the collision cells
         * within reach of the bounding box of i, j, k, l, until it returns true (then true).
         */
        template <class F>
        bool forNearby(const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k, const OpenMM::Vec3& l,
                       double reach, F&& visit);
    } veto;
};

} // namespace VesiclePlugin

#endif
