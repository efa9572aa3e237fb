#include "internal/mpcd/SRDCollision.h"

#include <cmath>

#include "internal/mpcd/Geometry.h"
#include "internal/mpcd/Random.h"

namespace VesiclePlugin {
namespace mpcd {

namespace {

/** Rotation matrix (times lambda) from axis k and angle cos/sin: Rodrigues' formula. */
inline void rotationMatrix(double kx, double ky, double kz, double c, double s, double lambda,
                           double R[9]) {
    const double oc = 1.0 - c;
    R[0] = lambda * (c + oc * kx * kx);
    R[1] = lambda * (oc * kx * ky - s * kz);
    R[2] = lambda * (oc * kx * kz + s * ky);
    R[3] = lambda * (oc * kx * ky + s * kz);
    R[4] = lambda * (c + oc * ky * ky);
    R[5] = lambda * (oc * ky * kz - s * kx);
    R[6] = lambda * (oc * kx * kz - s * ky);
    R[7] = lambda * (oc * ky * kz + s * kx);
    R[8] = lambda * (c + oc * kz * kz);
}

struct CellSums {
    double px = 0, py = 0, pz = 0;  // momentum (amu nm/ps)
    double M = 0;                   // mass
    double S = 0;                   // sum m v^2 (for the thermostat)
};

/** Pass 1 over one cell's slots: mass-weighted sums (velocities with the LE image shift). */
inline void accumulate(const ParticleArrays& P, const int* order, const int8_t* img, int s0, int s1,
                       double jump, CellSums& sums) {
    if (P.mass == nullptr) {
        double px = 0, py = 0, pz = 0, S = 0;
        for (int s = s0; s < s1; s++) {
            const int i = order[s];
            const double vx = P.vx[i] + img[s] * jump, vy = P.vy[i], vz = P.vz[i];
            px += vx;
            py += vy;
            pz += vz;
            S += vx * vx + vy * vy + vz * vz;
        }
        const double m = P.uniformMass;
        sums.px += m * px;
        sums.py += m * py;
        sums.pz += m * pz;
        sums.S += m * S;
        sums.M += m * (s1 - s0);
    } else {
        for (int s = s0; s < s1; s++) {
            const int i = order[s];
            const double m = P.mass[i];
            const double vx = P.vx[i] + img[s] * jump, vy = P.vy[i], vz = P.vz[i];
            sums.px += m * vx;
            sums.py += m * vy;
            sums.pz += m * vz;
            sums.S += m * (vx * vx + vy * vy + vz * vz);
            sums.M += m;
        }
    }
}

/** Extra bookkeeping for pass 2: momentum moment (stress) and momentum change. */
struct Moment {
    bool wantMoment = false;
    double centre[3] = {0, 0, 0};
    const Box* box = nullptr;
    double off = 0;
    double W[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
    double dp[3] = {0, 0, 0};
};

/** Pass 2: v <- u + R (v' - u) - f jump e_x. Track = also sum momentum changes / moments. */
template <bool Track>
inline void rotate(ParticleArrays& P, const int* order, const int8_t* img, int s0, int s1, double jump,
                   const double u[3], const double R[9], Moment* mom) {
    for (int s = s0; s < s1; s++) {
        const int i = order[s];
        const double sh = img[s] * jump;
        const double vx0 = P.vx[i], vy0 = P.vy[i], vz0 = P.vz[i];
        const double wx = vx0 + sh - u[0], wy = vy0 - u[1], wz = vz0 - u[2];
        const double vx = u[0] + R[0] * wx + R[1] * wy + R[2] * wz - sh;
        const double vy = u[1] + R[3] * wx + R[4] * wy + R[5] * wz;
        const double vz = u[2] + R[6] * wx + R[7] * wy + R[8] * wz;
        P.vx[i] = vx;
        P.vy[i] = vy;
        P.vz[i] = vz;
        if (Track) {
            const double m = P.massOf(i);
            const double d[3] = {m * (vx - vx0), m * (vy - vy0), m * (vz - vz0)};
            for (int a = 0; a < 3; a++) mom->dp[a] += d[a];
            if (mom->wantMoment) {
                const Box& b = *mom->box;
                const double r[3] = {detail::minImage(P.x[i] + img[s] * mom->off, mom->centre[0], b.L[0]),
                                     detail::minImage(P.y[i], mom->centre[1], b.L[1]),
                                     detail::minImage(P.z[i], mom->centre[2], b.L[2])};
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < 3; c++) mom->W[a][c] += d[a] * r[c];
            }
        }
    }
}

}  // namespace

template <class Geometry>
void collide(const SRDParameters& p, const Geometry& geom, const LeesEdwards& le, double t,
             const CellList& cells, ParticleArrays& solvent, const CellList* soluteCells,
             ParticleArrays* solute, uint64_t seed, uint64_t step, int cellBegin, int cellEnd,
             CollisionStats* stats, const CellList* imageCells, const ParticleArrays* images) {
    const Box& box = cells.box();
    const double a = cells.cellSize();
    const double jump = le.velocityJump(box);
    const double off = le.offset(box, t);
    const double ca = std::cos(p.alpha), sa = std::sin(p.alpha);
    const int* start = cells.cellStart();
    const int* order = cells.order();
    const int8_t* img = cells.slotImage();
    const int* ustart = soluteCells ? soluteCells->cellStart() : nullptr;
    const int* uorder = soluteCells ? soluteCells->order() : nullptr;
    const int8_t* uimg = soluteCells ? soluteCells->slotImage() : nullptr;
    const bool haveSolute = soluteCells != nullptr && solute != nullptr && solute->count > 0;
    const bool wantMoment = stats != nullptr && stats->wantMoment;
    const double mv = p.solventMass;
    const bool haveImages = Geometry::hasWalls && p.virtualDensity > 0 && p.wallScheme == WallScheme::Images &&
                            imageCells != nullptr && images != nullptr && images->count > 0;
    const bool lamura = p.virtualDensity > 0 && p.wallScheme == WallScheme::Lamura;
    const int* istart = haveImages ? imageCells->cellStart() : nullptr;
    const int* iorder = haveImages ? imageCells->order() : nullptr;
    const int8_t* iimg = haveImages ? imageCells->slotImage() : nullptr;

    // Software prefetch of the velocities of the cell kPrefetch cells ahead: the
    // particles of one cell are scattered (the grid shift changes every step),
    // so the gathers in pass 1 are cache misses; prefetching hides their latency.
    constexpr int kPrefetch = 4;
    for (int c = cellBegin; c < cellEnd; c++) {
        if (c + kPrefetch < cellEnd) {
            for (int s = start[c + kPrefetch], e = start[c + kPrefetch + 1]; s < e; s++) {
                const int i = order[s];
                __builtin_prefetch(solvent.vx + i, 1);
                __builtin_prefetch(solvent.vy + i, 1);
                __builtin_prefetch(solvent.vz + i, 1);
            }
        }
        const int s0 = start[c], s1 = start[c + 1];
        const int u0 = haveSolute ? ustart[c] : 0, u1 = haveSolute ? ustart[c + 1] : 0;
        const int nReal = (s1 - s0) + (u1 - u0);
        if (nReal == 0) continue;
        bool virt = false;
        double nv = 0;
        CounterRNG rng(seed, step, uint32_t(c), PurposeCollision);
        const int i0 = haveImages ? istart[c] : 0, i1 = haveImages ? istart[c + 1] : 0;
        if (i1 > i0) {
            virt = true;
            nv = i1 - i0;
        } else if (Geometry::hasWalls && lamura &&
                   (p.virtualCount == VirtualCount::Volume || p.virtualDensity > nReal)) {
            double lo[3];
            cells.cellLower(c, lo);
            virt = geom.cellCut(lo, a);
            if (virt) {
                if (p.virtualCount == VirtualCount::Volume)
                    nv = p.virtualDensity * (1.0 - insideFraction(geom, box, lo, a));
                else
                    nv = p.virtualDensity - nReal;
                if (!(nv > 0.0)) virt = false;
            }
        }
        if (nReal == 1 && !virt) continue;  // a lone particle is its own mean

        CellSums sums;
        accumulate(solvent, order, img, s0, s1, jump, sums);
        if (haveSolute) accumulate(*solute, uorder, uimg, u0, u1, jump, sums);

        double kx, ky, kz;
        rng.unitVector(kx, ky, kz);

        double Ptot[3] = {sums.px, sums.py, sums.pz};
        double Mtot = sums.M;
        const bool imageCell = virt && i1 > i0;
        if (imageCell) {
            CellSums all = sums;  // real + image sums
            accumulate(*images, iorder, iimg, i0, i1, jump, all);
            Ptot[0] = all.px;
            Ptot[1] = all.py;
            Ptot[2] = all.pz;
            Mtot = all.M;
        } else if (virt) {
            const double sigma = std::sqrt(nv * mv * p.kT);
            for (int d = 0; d < 3; d++) Ptot[d] += sigma * rng.gaussian();
            Mtot += nv * mv;
        }
        const double u[3] = {Ptot[0] / Mtot, Ptot[1] / Mtot, Ptot[2] / Mtot};

        double lambda = 1.0;
        // Cells with virtual particles are not scaled about u: there u is not the mean of
        // the rotated particles, so lambda != 1 would pull their mean towards u, a
        // spurious wall friction (measured: it turns the slit's slip from +2.8 % to -0.9 %).
        // Image cells are thermostatted after the rotation instead (below).
        if (p.thermostat != Thermostat::None && !virt) {
            // relative kinetic energy K = (S - 2 u.P + M u^2) / 2 (here P = M u)
            const double K = 0.5 * (sums.S - (u[0] * sums.px + u[1] * sums.py + u[2] * sums.pz));
            const double halfDof = 1.5 * (nReal - 1);
            if (K > 0.0) {
                const double Kt = (p.thermostat == Thermostat::Rescale) ? halfDof * p.kT
                                                                         : p.kT * rng.gamma(halfDof);
                lambda = std::sqrt(Kt / K);
                if (stats) stats->thermostatCells++;
            }
        }
        double R[9];
        rotationMatrix(kx, ky, kz, ca, sa, lambda, R);

        if (virt || wantMoment) {
            Moment mom;
            mom.wantMoment = wantMoment;
            mom.box = &box;
            mom.off = off;
            double lo[3];
            cells.cellLower(c, lo);
            for (int d = 0; d < 3; d++) mom.centre[d] = lo[d] + 0.5 * a;
            rotate<true>(solvent, order, img, s0, s1, jump, u, R, &mom);
            if (haveSolute) rotate<true>(*solute, uorder, uimg, u0, u1, jump, u, R, &mom);
            if (imageCell && p.thermostat != Thermostat::None && nReal >= 2) {
                // Image cells: the rotation about u (which includes the images) does not
                // conserve the real particles' energy, and the images are no heat bath.
                // Thermostat the real particles about their own new mean: this keeps
                // their momentum, so the wall friction is the rotation's alone.
                CellSums after;
                accumulate(solvent, order, img, s0, s1, jump, after);
                if (haveSolute) accumulate(*solute, uorder, uimg, u0, u1, jump, after);
                const double um[3] = {after.px / after.M, after.py / after.M, after.pz / after.M};
                const double K = 0.5 * (after.S - (um[0] * after.px + um[1] * after.py + um[2] * after.pz));
                const double halfDof = 1.5 * (nReal - 1);
                if (K > 0.0) {
                    const double Kt = (p.thermostat == Thermostat::Rescale) ? halfDof * p.kT
                                                                             : p.kT * rng.gamma(halfDof);
                    const double l = std::sqrt(Kt / K);
                    const double Rl[9] = {l, 0, 0, 0, l, 0, 0, 0, l};
                    rotate<false>(solvent, order, img, s0, s1, jump, um, Rl, nullptr);
                    if (haveSolute) rotate<false>(*solute, uorder, uimg, u0, u1, jump, um, Rl, nullptr);
                    if (stats) stats->thermostatCells++;
                }
            }
            if (stats) {
                for (int i = 0; i < 3; i++)
                    for (int j = 0; j < 3; j++) stats->collisionMoment[i][j] += mom.W[i][j];
                if (virt) {
                    for (int d = 0; d < 3; d++) stats->wallMomentum[d] -= mom.dp[d];
                    stats->virtualCells++;
                    stats->virtualParticles += (long long)std::lround(nv);
                }
            }
        } else {
            rotate<false>(solvent, order, img, s0, s1, jump, u, R, nullptr);
            if (haveSolute) rotate<false>(*solute, uorder, uimg, u0, u1, jump, u, R, nullptr);
        }
    }
}

template void collide<Bulk>(const SRDParameters&, const Bulk&, const LeesEdwards&, double, const CellList&,
                            ParticleArrays&, const CellList*, ParticleArrays*, uint64_t, uint64_t, int, int,
                            CollisionStats*, const CellList*, const ParticleArrays*);
template void collide<Slit>(const SRDParameters&, const Slit&, const LeesEdwards&, double, const CellList&,
                            ParticleArrays&, const CellList*, ParticleArrays*, uint64_t, uint64_t, int, int,
                            CollisionStats*, const CellList*, const ParticleArrays*);
template void collide<Cylinder>(const SRDParameters&, const Cylinder&, const LeesEdwards&, double,
                                const CellList&, ParticleArrays&, const CellList*, ParticleArrays*, uint64_t,
                                uint64_t, int, int, CollisionStats*, const CellList*,
                                const ParticleArrays*);

}  // namespace mpcd
}  // namespace VesiclePlugin
