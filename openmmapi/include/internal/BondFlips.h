#ifndef VESICLE_BONDFLIPS_H_
#define VESICLE_BONDFLIPS_H_

/*
 * BondFlips.h -- the Monte Carlo bond flips that make a MembraneForce's membrane fluid (docs/model.md
 * section 1), in one place with their implementation in src/membrane/BondFlips.cpp:
 *  - the move: MembraneCalculator::flipBonds, the local energy change and the Metropolis acceptance;
 *  - the veto hook: FlipVeto (below); MembraneCoupling's veto forbids a flip whose swept tetrahedron holds a
 *    solvent particle (it would change sides of the impermeable membrane);
 *  - the schedule: bondFlipAttemptsDue, asked by MembraneForceImpl before every step;
 *  - the random state and the counters: BondFlipState, one per Context, held by the platform kernel and written
 *    into its checkpoints.
 */

#include "MembraneForce.h"
#include "openmm/Vec3.h"
#include <iosfwd>
#include <random>
#include <vector>

namespace VesiclePlugin {

class MembraneCalculator;

/**
 * A test that can forbid a bond flip, e.g. because solvent particles lie in the tetrahedron (i, j, k, l) that the
 * surface sweeps when bond ij becomes kl (they would change sides of an impermeable membrane).
 */
struct FlipVeto {
    virtual ~FlipVeto() {}
    /**
     * Whether the flip of bond ij (triangles (i, j, k), (j, i, l)) to kl is forbidden; particles: the System
     * particles of i, j, k, l, in that order (they name the triangles).
     */
    virtual bool forbids(const int (&particles)[4], const OpenMM::Vec3& i, const OpenMM::Vec3& j,
                         const OpenMM::Vec3& k, const OpenMM::Vec3& l) = 0;
    /** Before the flips of a membrane at the System's positions (which stay in place while they run). */
    virtual void beginFlips(const std::vector<OpenMM::Vec3>& positions) {}
};

/**
 * The schedule: how many flips are attempted before the step numbered stepCount, attemptsPerBond times the
 * number of bonds (3/2 the triangles of a closed triangulation) every interval steps, none in between or without
 * flips (MembraneForce::setBondFlips).
 */
int bondFlipAttemptsDue(const MembraneForce& force, long long stepCount);

/** The bond flips' random state (Mersenne Twister, seeded from MembraneForce::getBondFlipSeed), kT and counters. */
class BondFlipState {
public:
    /** Seed the random state (a random seed if the force's is 0) and take the force's flip kT. */
    void initialize(const MembraneForce& force);
    /** Take the force's flip kT (MembraneForce::updateParametersInContext). */
    void setParameters(const MembraneForce& force);
    /**
     * attempts flips of calculator's triangulation at the given positions (MembraneCalculator::flipBonds), counted;
     * returns how many were accepted. OpenMMException if no flip kT is set.
     */
    int flip(MembraneCalculator& calculator, const std::vector<OpenMM::Vec3>& positions, int attempts, FlipVeto* veto);
    void getStatistics(long long& attempted, long long& accepted) const {
        attempted = attemptedCount;
        accepted = acceptedCount;
    }
    /** Write the counters and the random state (a checkpoint's part after the triangles). */
    void write(std::ostream& stream) const;
    /** Read what write() wrote, checked (OpenMMException naming what is wrong; this state is then unchanged). */
    void read(std::istream& stream);

private:
    std::mt19937_64 random;
    double kT = 0;
    long long attemptedCount = 0, acceptedCount = 0;
};

} // namespace VesiclePlugin

#endif
