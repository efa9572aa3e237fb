/*
 * SRDCollision.h -- the stochastic rotation dynamics (SRD) collision step of
 * multi-particle collision dynamics.
 *
 * Physics (physics.md section 3; A. Malevanets, R. Kapral, JCP 110, 8605
 * (1999); G. Gompper et al., Adv. Polym. Sci. 221, 1 (2009)): in every
 * collision cell with particles i of mass m_i and velocities v_i,
 *     u   = (sum_i m_i v_i + P_virt) / (sum_i m_i + M_virt)     (cell mean)
 *     v_i <- u + lambda R(k, alpha) (v_i - u)
 * with R the rotation by the fixed angle alpha about a random unit axis k per
 * cell, written with Rodrigues' formula
 *     R w = w cos(a) + (k x w) sin(a) + k (k . w)(1 - cos(a)).
 * lambda = 1 without thermostat: the collision conserves the momentum and the
 * kinetic energy of every cell exactly.
 *
 * Solutes: a second particle set (e.g. membrane vertices, own masses) can be
 * binned with the same grid shift (its own CellList) and joins the cell mean
 * and the rotation (physics.md section 4).
 *
 * Lees-Edwards: a particle held through its sheared image (CellList slot
 * flag f = -1, 0, +1) enters with vx + f shearRate Lz; the shift is removed
 * again after the rotation.
 *
 * Cell thermostat (optional), applied to the relative velocities w_i = v_i - u:
 *  - Thermostat::Rescale: lambda = sqrt(K_target / K) with K = sum m_i w_i^2 / 2
 *    and K_target = (3 (N_c - 1) / 2) kT: every cell is set exactly to kT.
 *    Simple, but not canonical (kinetic-energy fluctuations of a cell vanish).
 *  - Thermostat::MaxwellBoltzmann: the Maxwell-Boltzmann scaling (MBS) of
 *    C.-C. Huang, A. Chatterji, G. Sutmann, G. Gompper, R. G. Winkler,
 *    J. Comput. Phys. 229, 168 (2010), as in HOOMD-blue's SRD thermostat:
 *    K_target is drawn from the canonical distribution of the relative kinetic
 *    energy of N_c particles, a Gamma distribution of shape 3 (N_c - 1) / 2 and
 *    scale kT. This samples the canonical ensemble.
 *  Both conserve the cell momentum and never change u (the flow). Cells with
 *  fewer than 2 real particles, and cells that got virtual particles (those
 *  are already in contact with the wall's bath at kT), are not thermostatted.
 *
 * Virtual particles at walls (only real particles are rotated; the momentum
 * the walls take is accumulated in CollisionStats::wallMomentum):
 *  - WallScheme::Images (default): the caller passes the bounce-back images of
 *    the real particles near the wall (buildWallImages, WallImages.h) binned
 *    with the same shift; they enter u of the cells that hold them. This gives
 *    no slip (README); the Lamura scheme below does not at these parameters.
 *  - WallScheme::Lamura (A. Lamura, G. Gompper, T. Ihle, D. M. Kroll, EPL 56,
 *    319 (2001); physics.md section 5): a cell cut by the wall gets N_v virtual
 *    particles of mass m, total momentum P_virt drawn from a Gaussian of zero
 *    mean (wall at rest) and variance N_v m kT per component, where
 *    N_v = n - N_c if N_c < n (VirtualCount::FillToN, n =
 *    SRDParameters::virtualDensity) or N_v = n (1 - insideFraction)
 *    (VirtualCount::Volume, the expected count of HOOMD's fillers). Either way
 *    the measured slip length is ~0.15-0.2 a (n = 10, alpha = 130, h = 0.1).
 *
 * Random numbers: each cell draws from CounterRNG(seed, step, cell,
 * PurposeCollision), so the result does not depend on how the cell range is
 * split across threads, and a checkpoint needs only (seed, step).
 *
 * Units: alpha in rad, kT in kJ/mol, masses in amu, velocities nm/ps.
 */
#ifndef VESICLE_MPCD_SRDCOLLISION_H_
#define VESICLE_MPCD_SRDCOLLISION_H_

#include <cstdint>

#include "CellList.h"
#include "LeesEdwards.h"
#include "Particles.h"

namespace VesiclePlugin {
namespace mpcd {

enum class Thermostat { None, Rescale, MaxwellBoltzmann };

/** Virtual particles at walls (see the header comment). */
enum class WallScheme {
    Images,  ///< bounce-back images of the real particles near the wall (WallImages.h), default
    Lamura   ///< Lamura et al.: Gaussian momentum with the wall's mean (physics.md; leaves slip)
};
/** Lamura scheme only: how many virtual particles a cut cell gets. */
enum class VirtualCount {
    FillToN,  ///< n - N_c if N_c < n, else none (Lamura et al.)
    Volume    ///< n times the cell's outside volume fraction (HOOMD-blue's fillers, on average)
};

struct SRDParameters {
    double alpha = 130.0 * 3.14159265358979323846 / 180.0;  ///< rotation angle (rad)
    double kT = 1.0;                                         ///< thermal energy (kJ/mol)
    double solventMass = 1.0;                                ///< solvent and virtual particle mass (amu)
    Thermostat thermostat = Thermostat::None;
    int virtualDensity = 0;  ///< n for virtual particles in cut cells; 0 = no virtual particles
    WallScheme wallScheme = WallScheme::Images;       ///< used when virtualDensity > 0
    VirtualCount virtualCount = VirtualCount::FillToN;  ///< Lamura scheme only
};

/**
 * Optional sums over the processed cells (add to, never reset by collide()):
 *  collisionMoment[a][b] = sum_i Delta p_{i,a} r_{i,b}, r relative to the cell
 *      centre (image-consistent); the collisional stress of SRD is
 *      Pi^coll_{ba} = collisionMoment[a][b] / (V h)  (flux of a-momentum along b).
 *  wallMomentum: momentum given to the walls (minus the real particles' change).
 *  virtualCells / virtualParticles: how many cells got how many virtual particles.
 *  thermostatCells: cells that were rescaled.
 */
struct CollisionStats {
    double collisionMoment[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    double wallMomentum[3] = {0, 0, 0};
    long long virtualCells = 0;
    long long virtualParticles = 0;
    long long thermostatCells = 0;
    bool wantMoment = false;  ///< set true to compute collisionMoment (costs a little)
};

/**
 * SRD collision of the cells [cellBegin, cellEnd) of `cells`.
 *  solvent:      the binned particles (positions used only for the stress).
 *  soluteCells, solute: optional second set binned with the same shift (or nullptr).
 *  geom:         Bulk, Slit or Cylinder (decides which cells are cut by walls).
 *  le, t:        Lees-Edwards shear and the current time (for the image shift).
 *  imageCells, images: the wall images (WallScheme::Images) binned with the
 *                same shift, or nullptr (then no virtual particles in that scheme).
 *                They only enter the cell means; never written.
 * Thread-safe for disjoint cell ranges (writes only the velocities of particles
 * in those cells; stats must then be per thread).
 */
template <class Geometry>
void collide(const SRDParameters& p, const Geometry& geom, const LeesEdwards& le, double t,
             const CellList& cells, ParticleArrays& solvent, const CellList* soluteCells,
             ParticleArrays* solute, uint64_t seed, uint64_t step, int cellBegin, int cellEnd,
             CollisionStats* stats = nullptr, const CellList* imageCells = nullptr,
             const ParticleArrays* images = nullptr);

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
