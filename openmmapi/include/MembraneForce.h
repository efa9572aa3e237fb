#ifndef VESICLE_MEMBRANE_FORCE_H_
#define VESICLE_MEMBRANE_FORCE_H_

#include "openmm/Context.h"
#include "openmm/Force.h"
#include <string>
#include <vector>

namespace VesiclePlugin {

/**
 * The energies of one membrane in a Context, as computed by MembraneForce::getMeasurements().
 * Lengths in nm, areas in nm^2, volumes in nm^3, energies in kJ/mol.
 */
struct MembraneMeasurements {
    double area;            ///< A = sum of triangle areas (nm^2)
    double volume;          ///< V = (1/6) sum r1.(r2 x r3) over triangles (nm^3); positive for outward normals
    double tetherEnergy;    ///< attractive tether energy of the bonds (kJ/mol)
    double repulsionEnergy; ///< excluded-volume energy of all vertex pairs (kJ/mol)
    double bendingEnergy;   ///< Gompper–Kroll bending energy (kJ/mol)
    double areaEnergy;      ///< global area constraint energy (kJ/mol)
    double volumeEnergy;    ///< global volume constraint energy (kJ/mol)
};

/**
 * The Noguchi–Gompper dynamically triangulated membrane (H. Noguchi, G. Gompper, PRE 72, 011901 (2005)).
 *
 * The force holds one or more closed membranes, each a closed, consistently oriented triangulated
 * surface whose vertices are System particles. Triangles are listed counterclockwise seen from outside
 * (outward normals). The bonds of the membrane are the edges of its triangles. The energy is
 *
 *   U = U_att + U_rep + U_bend + U_A + U_V
 *
 * - Tether (bonded pairs only): U_att(r) = eps exp[b/(l_c0 - r)] / (l_max - r) for r > l_c0, else 0.
 * - Excluded volume (all vertex pairs of a membrane): U_rep(r) = eps exp[b/(r - l_c1)] / (r - l_min)
 *   for r < l_c1, else 0. U_att diverges at l_max and U_rep at l_min, so no bond stretches past l_max and
 *   no two vertices come closer than l_min: the surface cannot cross itself. A configuration beyond those
 *   limits has infinite energy, and asking for its forces raises an exception.
 * - Bending, Gompper–Kroll discretization of (kappa/2) int (C1 + C2)^2 dS: for each bond ij with the
 *   two triangles (i, j, k) and (j, i, l), theta1 and theta2 the angles at k and l,
 *   sigma_ij = l_ij (cot theta1 + cot theta2)/2, sigma_i = (1/4) sum_j sigma_ij l_ij and
 *   U_bend = (kappa/2) sum_i (1/sigma_i) |sum_j (sigma_ij/l_ij) r_ij|^2 with r_ij = r_i - r_j.
 * - Global constraints, per membrane: U_A = k_A (A - A0)^2 / (2 A0) and U_V = k_V (V - V0)^2 / (2 V0).
 *
 * The forces are the exact analytic gradient of U.
 *
 * Every strength is zero by default, so the force computes exactly the terms that were switched on:
 * the paper's model uses eps = kBT (setTetherParameters), kappa = 20 kBT (setBendingRigidity), and area and
 * volume constraints stiff enough to hold A and V within 1 % (setAreaConstraint, setVolumeConstraint).
 * The tether lengths default to the paper's l_min = 0.67, l_c1 = 0.85, l_c0 = 1.15, l_max = 1.33 and
 * b = 1, all in nm (sigma = 1 nm).
 *
 * The force owns the triangulation. A Context holds its own copy, which Monte Carlo bond flips may change
 * while it runs: read it with getTrianglesInContext() and replace it with setTrianglesInContext().
 * updateParametersInContext() copies the strengths and lengths, never the triangles.
 *
 * Checkpoints: the Context gets a parameter "MembraneForce.triangulation", a hash of the triangles of all its
 * MembraneForces, which OpenMM saves in checkpoints and States. When one is loaded whose triangles are not those in
 * the Context (OpenMM's checkpoints hold the triangles only under MPCDIntegrator), the next step or force evaluation
 * raises an OpenMMException that says how to restore them: createCheckpoint()/loadCheckpoint() here, or
 * VesiclePlugin::createContextCheckpoint()/loadContextCheckpoint() for the whole Context.
 *
 * Positions are used as they are (no periodic images): a membrane must be contiguous in space.
 */
class OPENMM_EXPORT MembraneForce : public OpenMM::Force {
public:
    /** Create a MembraneForce with no membranes and all strengths zero. */
    MembraneForce();

    /** The number of membranes: one more than the largest membrane index given to addTriangle() or a constraint. */
    int getNumMembranes() const;
    /** The number of triangles of all membranes. */
    int getNumTriangles() const;
    /**
     * Add a triangle of the membrane with index membrane.
     *
     * @param p1, p2, p3  the System particle indices of its corners, counterclockwise seen from outside
     * @param membrane    the index of the membrane it belongs to (0 for a force with one membrane)
     * @return the index of the triangle
     */
    int addTriangle(int p1, int p2, int p3, int membrane = 0);
    /** Get the corners and the membrane of the triangle with index index. */
    void getTriangleParameters(int index, int& p1, int& p2, int& p3, int& membrane) const;
    /** Set the corners and the membrane of the triangle with index index (before a Context is created). */
    void setTriangleParameters(int index, int p1, int p2, int p3, int membrane = 0);

    /** Get the bending rigidity kappa (kJ/mol), the same for every membrane of this force. */
    double getBendingRigidity() const;
    /** Set the bending rigidity kappa (kJ/mol), the same for every membrane of this force; kappa >= 0. */
    void setBendingRigidity(double kappa);

    /**
     * Set the tether and excluded-volume potentials.
     *
     * @param energy  the prefactor eps (kJ/mol); the paper uses kBT; 0 switches both terms off
     * @param lmin    distance where U_rep diverges (nm)
     * @param lc1     range of the repulsion (nm), lmin < lc1
     * @param lc0     distance where the tether starts to pull (nm), lc1 <= lc0
     * @param lmax    distance where U_att diverges (nm), lc0 < lmax
     * @param b       the length in the exponents (nm), b > 0
     */
    void setTetherParameters(double energy, double lmin = 0.67, double lc1 = 0.85, double lc0 = 1.15,
                             double lmax = 1.33, double b = 1.0);
    /** Get the tether and excluded-volume parameters (kJ/mol and nm); see setTetherParameters(). */
    void getTetherParameters(double& energy, double& lmin, double& lc1, double& lc0, double& lmax, double& b) const;

    /**
     * Set the global area constraint U_A = kA (A - A0)^2 / (2 A0) of one membrane.
     *
     * @param kA        the stiffness (kJ/mol/nm^2), >= 0; 0 switches the constraint off
     * @param A0        the target area (nm^2), > 0 when kA > 0
     * @param membrane  the membrane index
     */
    void setAreaConstraint(double kA, double A0, int membrane = 0);
    /** Get the area constraint of one membrane: kA (kJ/mol/nm^2) and A0 (nm^2). */
    void getAreaConstraint(int membrane, double& kA, double& A0) const;
    /**
     * Set the global volume constraint U_V = kV (V - V0)^2 / (2 V0) of one membrane.
     *
     * @param kV        the stiffness (kJ/mol/nm^3), >= 0; 0 switches the constraint off
     * @param V0        the target volume (nm^3), > 0 when kV > 0
     * @param membrane  the membrane index
     */
    void setVolumeConstraint(double kV, double V0, int membrane = 0);
    /** Get the volume constraint of one membrane: kV (kJ/mol/nm^3) and V0 (nm^3). */
    void getVolumeConstraint(int membrane, double& kV, double& V0) const;

    /**
     * Switch on Monte Carlo bond flips, which make the membrane fluid (docs/model.md section 1). Every interval
     * steps of whatever integrator runs the Context, attemptsPerBond times the number of bonds flips are tried
     * one after another: a bond ij shared by triangles (i, j, k) and (j, i, l), chosen uniformly, is replaced by
     * kl with probability min[1, exp(-dU/kT)], dU the change of the whole energy of this force. Flips are
     * rejected when k and l are already bonded, when a degree would leave 3..9 or when |r_k - r_l| >= l_max.
     * The flip rate, attemptsPerBond / (interval dt), sets the membrane viscosity: fewer flips, more viscous.
     *
     * @param kT               the thermal energy of the Metropolis test (kJ/mol), > 0
     * @param attemptsPerBond  attempts per bond each time (0 switches flips off)
     * @param interval         the number of steps between flip sweeps, >= 1
     */
    void setBondFlips(double kT, double attemptsPerBond, int interval = 1);
    /** Get the bond flip parameters; see setBondFlips(). */
    void getBondFlips(double& kT, double& attemptsPerBond, int& interval) const;
    /** The seed of the flips' random numbers (0, the default: chosen from the clock at Context creation). */
    int getBondFlipSeed() const { return flipSeed; }
    void setBondFlipSeed(int seed) { flipSeed = seed; }
    /**
     * Try attempts bond flips in a Context now (with the kT of setBondFlips, which must be positive), whether or
     * not flips happen automatically. Returns the number accepted.
     */
    int attemptBondFlips(OpenMM::Context& context, int attempts);
    /** The numbers of bond flips attempted and accepted in a Context so far. */
    void getBondFlipStatistics(OpenMM::Context& context, long long& attempted, long long& accepted);

    /**
     * Copy the strengths, tether lengths and constraints into a Context (not the triangles, which a Context
     * may have changed by bond flips). The membranes' number must not have changed.
     */
    void updateParametersInContext(OpenMM::Context& context);
    /** Area, volume and each energy term of one membrane at the Context's current positions. */
    MembraneMeasurements getMeasurements(OpenMM::Context& context, int membrane = 0);
    /**
     * The current triangles of a Context, as System particle indices (p1, p2, p3 of triangle t at
     * 3t, 3t+1, 3t+2), in the order of this force's triangles; each triangle keeps its membrane.
     */
    std::vector<int> getTrianglesInContext(OpenMM::Context& context);
    /**
     * Replace the triangles of a Context (same format as getTrianglesInContext()). Each membrane must keep
     * its number of triangles and its set of vertices, and stay a closed, consistently oriented surface.
     */
    void setTrianglesInContext(OpenMM::Context& context, const std::vector<int>& triangles);
    /**
     * The state a Context adds to this force, as bytes: its triangles (bond flips change them), the flips' random
     * state and counts, in a frame with a format version and a checksum. OpenMM's Context::createCheckpoint()
     * holds them under MPCDIntegrator only (its kernel writes them); with any other integrator save them with this,
     * or save the whole Context with VesiclePlugin::createContextCheckpoint() (ContextCheckpoint.h).
     */
    std::string createCheckpoint(OpenMM::Context& context);
    /**
     * Restore a state written by createCheckpoint() for this force (in this or another Context of the same System).
     * A damaged or cut one raises an OpenMMException saying "corrupted" or "truncated"; triangles that are not a
     * closed, oriented surface of the membrane's vertices raise too.
     */
    void loadCheckpoint(OpenMM::Context& context, const std::string& checkpointData);

    bool usesPeriodicBoundaryConditions() const { return false; }

    /** Parameters of one membrane (a plain record; use the setters above). */
    struct MembraneParameters {
        double areaStiffness = 0, targetArea = 0, volumeStiffness = 0, targetVolume = 0;
    };
    /** Corners and membrane of one triangle (a plain record). */
    struct TriangleInfo {
        int p1, p2, p3, membrane;
    };

protected:
    OpenMM::ForceImpl* createImpl() const;

private:
    MembraneParameters& membraneParameters(int membrane);
    std::vector<TriangleInfo> triangles;
    std::vector<MembraneParameters> membranes;
    double kappa;
    double tetherEnergy, lmin, lc1, lc0, lmax, tetherB;
    double flipKT = 0, flipAttemptsPerBond = 0;
    int flipInterval = 1, flipSeed = 0;
};

} // namespace VesiclePlugin

#endif
