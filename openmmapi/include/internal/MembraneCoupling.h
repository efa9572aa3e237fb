#ifndef VESICLE_MEMBRANE_COUPLING_H_
#define VESICLE_MEMBRANE_COUPLING_H_

#include "internal/Executor.h"
#include "internal/MPCDSolvent.h"
#include "internal/MembraneBounce.h"
#include "internal/MembraneCalculator.h"
#include "openmm/Vec3.h"
#include <iosfwd>
#include <vector>

namespace VesiclePlugin {

/**
 * The coupling of the membranes and the MPCD solvent (physics.md section 4), apart from the collisions (where
 * the vertices are solutes like any other): the solvent cannot cross a membrane, and bond flips cannot carry
 * solvent across one. This is where a solvent particle bounces off a triangle (the contact geometry itself is
 * MembraneBounce).
 *
 * Near particles. At the start of a collision interval the particles whose path can reach a membrane before
 * the next collision (within |v| h of a cell of the membrane's grid, whose cells hold the triangles widened by a
 * margin for the membrane's own motion) are chosen; all others stream freely with the bulk at the collision
 * (MPCDSolvent). A near particle waits with the bulk while its path plus the vertices' displacement cannot cover
 * its clearance (a lower bound on its distance to the surface); once it can, it streams with the MD steps. If a
 * vertex moves farther than the margin, the others are brought to the present and chosen again.
 *
 * Bounces. Over an MD step the vertices move linearly from their positions before the step to those after its
 * drift; a near particle's straight path is tested against those moving triangles (every crossing is found,
 * so no particle changes sides) and reflected at each contact relative to the contact point. The contact is a
 * two-body elastic collision of the particle (mass m) with the contact point, of effective mass
 * M = 1 / sum_k w_k^2 / m_k (barycentric weights w_k, vertex masses m_k): J = -2 mu (v - sum_k w_k v_k) with
 * mu = m M / (m + M), the particle gains J and vertex k loses w_k J. The vertex velocities v_k are their
 * present ones, which for every vertex that felt no tether wall in the step are exactly the velocities it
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
    /** The triangles changed (bond flips): the same vertices, other corners. */
    void setCorners(const std::vector<int>& newCorners) { corners = newCorners; }
    /** The near particles that have streamed with the MD steps (storage indices): they are at the step's time. */
    const std::vector<int>& streamed();
    /** The number of contacts of solvent particles with membranes so far. */
    long long numBounces() const { return bounces; }
    /** The veto for bond flips: a flip is forbidden when a solvent particle lies in the tetrahedron it sweeps. */
    FlipVeto& flipVeto(MPCDSolvent& solvent);
    void writeCheckpoint(std::ostream& stream) const;
    void readCheckpoint(std::istream& stream, int numSystemParticles);

private:
    /** Choose the near particles anew, elapsed (ps) into the interval (the others are brought to it). */
    void select(MPCDSolvent& solvent, const std::vector<OpenMM::Vec3>& positions, double elapsed, Executor& executor);
    /** Near particle n, waiting at the solvent's streamedTime(), joins the MD steps at time t. */
    void activate(MPCDSolvent& solvent, size_t n, double t);
    /** activeNear and lazyList from nearActive. */
    void rebuildLists();
    MembraneBounce surface;
    std::vector<int> corners;
    bool sheared = false;
    MPCDSolvent* fluid = nullptr;
    // The near particles, whether each streams with the MD steps (active) or waits (lazy) and, for a lazy one,
    // its clearance then and a bound on its speed.
    std::vector<int> near, activeList;
    std::vector<char> nearActive;
    std::vector<double> nearClearance, nearPathSpeed;
    long long numLazy = 0, generation = 0;
    // The near entries that stream with the steps (in the particles' order) and those that wait.
    std::vector<int> activeNear, lazyList, joined, merged;
    bool listsStale = false;
    double nearTime = 0;        // how far into the interval the active near particles have streamed (ps)
    std::vector<OpenMM::Vec3> reference; // the System's positions when the near particles were chosen
    double displacement = 0;    // the largest distance of a vertex from there since
    double flipHeight = 0;      // the largest height of the tetrahedra of the flips allowed since
    long long bounces = 0;
    /** Per thread of streamStep: its triangle search state, contacts and counts. */
    struct Work {
        MembraneBounce::Scratch scratch;
        std::vector<MembraneBounce::Contact> contacts;
        std::vector<int> contactParticle; // the solvent particle of each contact (storage index)
        std::vector<int> candidates;      // select(): the near particles of the thread's range
        std::vector<double> clearances, speeds;
    };
    std::vector<Work> work;
    struct Veto : FlipVeto {
        MembraneCoupling* coupling = nullptr;
        long long binnedGeneration = -1;
        int n[3] = {1, 1, 1};
        std::vector<int> cellStart, cellParticles;
        bool forbids(const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k, const OpenMM::Vec3& l) override;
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
