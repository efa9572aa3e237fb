#include "internal/MembraneCalculator.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <functional>
#include <cmath>
#include <limits>
#include <sstream>

using namespace VesiclePlugin;
using OpenMM::OpenMMException;
using OpenMM::Vec3;

namespace {

const double INF = std::numeric_limits<double>::infinity();

// Verlet skin of the excluded-volume pair list (nm): the list is rebuilt when a vertex has moved skin/2.
const double NEIGHBOR_SKIN = 0.3;

// An evaluation is cut into parts, one per this many vertices (at most MAX_PARTS), each summed into its own
// force buffer; the buffers are added in order. The number of parts depends on the membrane alone, so the result
// is the same on any number of threads; a membrane of one part runs on the calling thread. Handing a part to
// another thread has a fixed cost, so a part must hold enough vertices to pay for it: with the CPU platform's
// SpinningExecutor two parts pay from about 640 vertices (measured: docs/performance.md, "Threads").
const int VERTICES_PER_PART = 320;
const int MAX_PARTS = 16;

// U_att(r) = eps exp[b/(lc0 - r)]/(lmax - r) for lc0 < r < lmax; returns U and sets dUdr.
inline double tetherAttraction(double r, const MembraneModelParameters& p, double& dUdr) {
    const double x = p.lc0 - r, y = p.lmax - r;
    const double u = p.tetherEnergy * std::exp(p.b / x) / y;
    dUdr = u * (p.b / (x * x) + 1.0 / y);
    return u;
}

// U_rep(r) = eps exp[b/(r - lc1)]/(r - lmin) for lmin < r < lc1; returns U and sets dUdr.
inline double tetherRepulsion(double r, const MembraneModelParameters& p, double& dUdr) {
    const double x = r - p.lc1, y = r - p.lmin;
    const double u = p.tetherEnergy * std::exp(p.b / x) / y;
    dUdr = -u * (p.b / (x * x) + 1.0 / y);
    return u;
}

// The share of a tether or excluded-volume term within distance y of its wall (l_max - r or r - l_min) that is
// "fast" (MembraneCalculator::TetherPart): 0 for y >= zone, 1 for y <= zone - width, a C2 quintic between.
// Returns S and sets dSdy.
inline double fastShare(double y, double zone, double width, double& dSdy) {
    const double s = (zone - y) / width;
    if (s <= 0) {
        dSdy = 0;
        return 0;
    }
    if (s >= 1) {
        dSdy = 0;
        return 1;
    }
    dSdy = -30 * s * s * (1 - s) * (1 - s) / width;
    return s * s * s * (10 + s * (-15 + 6 * s));
}

// The part of u (and its derivative along r) that `part` asks for, with S(y) and dy/dr = sign.
inline void takePart(MembraneCalculator::TetherPart part, double y, double sign, double zone, double& u, double& dUdr) {
    if (part == MembraneCalculator::TetherPart::All)
        return;
    double dSdy;
    const double S = fastShare(y, zone, zone / 3, dSdy);
    const double dSdr = dSdy * sign;
    if (part == MembraneCalculator::TetherPart::Fast) {
        dUdr = S * dUdr + u * dSdr;
        u *= S;
    }
    else {
        dUdr = (1 - S) * dUdr - u * dSdr;
        u *= 1 - S;
    }
}

void requireNonNegative(double value, const char* what) {
    if (!(value >= 0) || !std::isfinite(value))
        throw OpenMMException(std::string("MembraneForce: ") + what + " must be finite and non-negative");
}

} // namespace

MembraneModelParameters MembraneModelParameters::fromForce(const MembraneForce& force) {
    MembraneModelParameters p;
    p.kappa = force.getBendingRigidity();
    force.getTetherParameters(p.tetherEnergy, p.lmin, p.lc1, p.lc0, p.lmax, p.b);
    requireNonNegative(p.kappa, "the bending rigidity");
    requireNonNegative(p.tetherEnergy, "the tether energy");
    if (!(p.lmin > 0 && p.lmin < p.lc1 && p.lc1 <= p.lc0 && p.lc0 < p.lmax && std::isfinite(p.lmax) && p.b > 0 &&
          std::isfinite(p.b)))
        throw OpenMMException("MembraneForce: tether lengths must satisfy 0 < lmin < lc1 <= lc0 < lmax and b > 0");
    p.membranes.resize(force.getNumMembranes());
    for (int m = 0; m < force.getNumMembranes(); m++) {
        auto& mp = p.membranes[m];
        force.getAreaConstraint(m, mp.areaStiffness, mp.targetArea);
        force.getVolumeConstraint(m, mp.volumeStiffness, mp.targetVolume);
        requireNonNegative(mp.areaStiffness, "the area stiffness kA");
        requireNonNegative(mp.volumeStiffness, "the volume stiffness kV");
        if (mp.areaStiffness > 0 && !(mp.targetArea > 0 && std::isfinite(mp.targetArea)))
            throw OpenMMException("MembraneForce: the target area A0 of membrane " + std::to_string(m) + " must be positive");
        if (mp.volumeStiffness > 0 && !(mp.targetVolume > 0 && std::isfinite(mp.targetVolume)))
            throw OpenMMException("MembraneForce: the target volume V0 of membrane " + std::to_string(m) + " must be positive");
    }
    return p;
}

void MembraneCalculator::initialize(const MembraneForce& force, int numParticles) {
    std::vector<int> corners(3 * force.getNumTriangles()), membranes(force.getNumTriangles());
    for (int t = 0; t < force.getNumTriangles(); t++)
        force.getTriangleParameters(t, corners[3 * t], corners[3 * t + 1], corners[3 * t + 2], membranes[t]);
    MembraneMesh newMesh;
    newMesh.build(numParticles, force.getNumMembranes(), corners, membranes);
    MembraneModelParameters newParams = MembraneModelParameters::fromForce(force);
    setMesh(newMesh);
    setParameters(newParams);
}

void MembraneCalculator::setMesh(const MembraneMesh& newMesh) {
    mesh = newMesh;
    const int nv = mesh.numVertices(), nt = mesh.numTriangles(), nm = mesh.numMembranes;
    pos.resize(nv);
    cotangent.resize(3 * nt);
    triangleArea.resize(nt);
    triangleVolume.resize(nt);
    bendU.resize(nv);
    bendS.resize(nv);
    membraneArea.resize(nm);
    membraneVolume.resize(nm);
    areaFactor.resize(nm);
    volumeFactor.resize(nm);
    grids.resize(nm);
    vertexCell.resize(nv);
    cellVertices.resize(nv);
    neighborListValid = false;
}

void MembraneCalculator::setParameters(const MembraneModelParameters& newParams) {
    if ((int) newParams.membranes.size() != mesh.numMembranes)
        throw OpenMMException("MembraneForce: the number of membranes has changed (" + std::to_string(mesh.numMembranes) +
                              " in the Context, " + std::to_string(newParams.membranes.size()) + " in the force)");
    params = newParams;
    neighborListValid = false; // l_c1 may have changed
}

void MembraneCalculator::gatherPositions(const std::vector<Vec3>& positions) {
    for (int v = 0; v < mesh.numVertices(); v++) {
        const Vec3& r = positions[mesh.particles[v]];
        if (!(std::isfinite(r[0]) && std::isfinite(r[1]) && std::isfinite(r[2])))
            throw OpenMMException("MembraneForce: the position of particle " + std::to_string(mesh.particles[v]) +
                                  " is not finite (NaN or infinity)");
        pos[v] = r;
    }
}

void MembraneCalculator::triangleStage(int t0, int t1) {
    for (int t = t0; t < t1; t++) {
        const int* c = &mesh.triangles[3 * t];
        const Vec3 &p0 = pos[c[0]], &p1 = pos[c[1]], &p2 = pos[c[2]];
        const Vec3 e01 = p1 - p0, e02 = p2 - p0, e12 = p2 - p1;
        const double twiceArea = std::sqrt(e01.cross(e02).dot(e01.cross(e02)));
        const double inv = 1.0 / twiceArea;
        // cot of the angle at corner k = (u.v)/|u x v| with u, v the edges leaving corner k.
        cotangent[3 * t + 0] = e01.dot(e02) * inv;
        cotangent[3 * t + 1] = -e01.dot(e12) * inv;
        cotangent[3 * t + 2] = e02.dot(e12) * inv;
        triangleArea[t] = 0.5 * twiceArea;
        triangleVolume[t] = p0.dot(p1.cross(p2)) / 6.0;
    }
}

double MembraneCalculator::vertexStage(int v0, int v1) {
    const double kappa = params.kappa;
    if (kappa == 0) {
        for (int v = v0; v < v1; v++) {
            bendU[v] = Vec3();
            bendS[v] = 0;
        }
        return 0;
    }
    double energy = 0;
    for (int v = v0; v < v1; v++) {
        Vec3 L;
        double sigma = 0;
        const Vec3& pv = pos[v];
        for (int i = mesh.vertexTriangleBegin[v]; i < mesh.vertexTriangleBegin[v + 1]; i++) {
            const int t = mesh.vertexTriangles[i], c = mesh.vertexCorner[i];
            const int a = (c + 1) % 3, b = (c + 2) % 3;
            const Vec3 ra = pv - pos[mesh.triangles[3 * t + a]], rb = pv - pos[mesh.triangles[3 * t + b]];
            const double cotA = cotangent[3 * t + a], cotB = cotangent[3 * t + b];
            // Bond (v, a) is opposite corner b, bond (v, b) opposite corner a: sigma_ij/l_ij = (cot + cot')/2.
            L += ra * (0.5 * cotB) + rb * (0.5 * cotA);
            sigma += 0.125 * (cotB * ra.dot(ra) + cotA * rb.dot(rb));
        }
        const double L2 = L.dot(L);
        energy += 0.5 * kappa * L2 / sigma;
        bendU[v] = L * (kappa / sigma);
        bendS[v] = -0.5 * kappa * L2 / (sigma * sigma);
    }
    return energy;
}

void MembraneCalculator::finishTotals() {
    for (int m = 0; m < mesh.numMembranes; m++) {
        double area = 0, volume = 0;
        for (int t = mesh.membraneTriangleBegin[m]; t < mesh.membraneTriangleBegin[m + 1]; t++) {
            area += triangleArea[t];
            volume += triangleVolume[t];
        }
        if (!(volume > 0)) {
            std::stringstream s;
            s << "MembraneForce: membrane " << m << " has volume " << volume
              << " <= 0: its triangles are oriented inward (list them counterclockwise seen from outside)";
            throw OpenMMException(s.str());
        }
        membraneArea[m] = area;
        membraneVolume[m] = volume;
        const auto& mp = params.membranes[m];
        areaFactor[m] = mp.areaStiffness > 0 ? mp.areaStiffness * (area - mp.targetArea) / mp.targetArea : 0.0;
        volumeFactor[m] = mp.volumeStiffness > 0 ? mp.volumeStiffness * (volume - mp.targetVolume) / mp.targetVolume : 0.0;
    }
}

double MembraneCalculator::areaEnergy(int m) const {
    const auto& mp = params.membranes[m];
    const double d = membraneArea[m] - mp.targetArea;
    return mp.areaStiffness > 0 ? 0.5 * mp.areaStiffness * d * d / mp.targetArea : 0.0;
}

double MembraneCalculator::volumeEnergy(int m) const {
    const auto& mp = params.membranes[m];
    const double d = membraneVolume[m] - mp.targetVolume;
    return mp.volumeStiffness > 0 ? 0.5 * mp.volumeStiffness * d * d / mp.targetVolume : 0.0;
}

template <int k>
inline void MembraneCalculator::bendingCorner(int t, const int* c, const Vec3* edge, const double* length2, double s,
                                              double invS3, Vec3* grad) const {
    constexpr int a = (k + 1) % 3, b = (k + 2) % 3;
    const int ia = c[a], ib = c[b];
    // The bond (a, b) opposite corner k enters G_t = cot_k Q_k (see the header).
    const Vec3& e = edge[a]; // p_b - p_a
    const Vec3 du = bendU[ia] - bendU[ib];
    const double ss = bendS[ia] + bendS[ib];
    const double cot = cotangent[3 * t + k];
    const double Q = -0.5 * du.dot(e) + 0.125 * ss * length2[a];
    const Vec3 gEdge = (du * 0.5 - e * (0.25 * ss)) * cot; // d(cot_k Q_k)/dp_a at fixed cot_k
    // Gradient of cot_k = d/s, u = p_a - p_k, v = p_b - p_k, d = u.v = cot_k s:
    // dcot/du = |v|^2 (|u|^2 v - d u)/s^3 and dcot/dv = |u|^2 (|v|^2 u - d v)/s^3.
    const Vec3& u = edge[k];
    const Vec3 v = -edge[b];
    const double uu = length2[k], vv = length2[b], d = cot * s;
    const Vec3 dCotdU = (v * uu - u * d) * (vv * invS3 * Q);
    const Vec3 dCotdV = (u * vv - v * d) * (uu * invS3 * Q);
    grad[a] += gEdge + dCotdU;
    grad[b] += dCotdV - gEdge;
    grad[k] -= dCotdU + dCotdV;
}

void MembraneCalculator::triangleForces(int t0, int t1, Vec3* force) const {
    const bool bending = params.kappa != 0;
    for (int t = t0; t < t1; t++) {
        const int m = mesh.triangleMembrane[t];
        const double fa = areaFactor[m], fv = volumeFactor[m];
        if (!bending && fa == 0 && fv == 0)
            continue;
        const int* c = &mesh.triangles[3 * t];
        const Vec3 p[3] = {pos[c[0]], pos[c[1]], pos[c[2]]};
        // edge[k] runs from corner k to corner k+1; length2[k] is its squared length.
        const Vec3 edge[3] = {p[1] - p[0], p[2] - p[1], p[0] - p[2]};
        const double length2[3] = {edge[0].dot(edge[0]), edge[1].dot(edge[1]), edge[2].dot(edge[2])};
        const double s = 2 * triangleArea[t]; // |u x v| for the two edges leaving any corner
        Vec3 grad[3];
        if (bending) {
            const double invS3 = 1.0 / (s * s * s);
            bendingCorner<0>(t, c, edge, length2, s, invS3, grad);
            bendingCorner<1>(t, c, edge, length2, s, invS3, grad);
            bendingCorner<2>(t, c, edge, length2, s, invS3, grad);
        }
        if (fa != 0) {
            // dA_t/dp_i = (1/2) n_hat x (p_{i+2} - p_{i+1}) = (1/2) n_hat x edge[i+1].
            const Vec3 nHalf = edge[0].cross(-edge[2]) * (0.5 * fa / s);
            grad[0] += nHalf.cross(edge[1]);
            grad[1] += nHalf.cross(edge[2]);
            grad[2] += nHalf.cross(edge[0]);
        }
        if (fv != 0) {
            // dV_t/dp_0 = p_1 x p_2 / 6, cyclically.
            const double f = fv / 6.0;
            grad[0] += p[1].cross(p[2]) * f;
            grad[1] += p[2].cross(p[0]) * f;
            grad[2] += p[0].cross(p[1]) * f;
        }
        for (int k = 0; k < 3; k++)
            force[c[k]] -= grad[k];
    }
}

double MembraneCalculator::tetherTerms(int e0, int e1, Vec3* force, long long* overstretched, TetherPart part) const {
    if (params.tetherEnergy == 0)
        return 0;
    const double start = part == TetherPart::Fast ? params.lmax - fastZone(true) : params.lc0;
    const double lc0Squared = start * start;
    double energy = 0;
    for (int e = e0; e < e1; e++) {
        const int i = mesh.edges[2 * e], j = mesh.edges[2 * e + 1];
        const Vec3 d = pos[i] - pos[j];
        const double r2 = d.dot(d);
        if (r2 <= lc0Squared)
            continue;
        const double r = std::sqrt(r2);
        if (r >= params.lmax) {
            if (*overstretched < 0)
                *overstretched = (long long) i * mesh.numVertices() + j;
            energy = INF;
            continue;
        }
        double dUdr;
        double u = tetherAttraction(r, params, dUdr);
        takePart(part, params.lmax - r, -1.0, fastZone(true), u, dUdr);
        energy += u;
        if (force) {
            const Vec3 f = d * (-dUdr / r);
            force[i] += f;
            force[j] -= f;
        }
    }
    return energy;
}

void MembraneCalculator::updateNeighborList(double reserve) {
    // Pairs closer than l_c1 + skin at the last build contain every pair closer than l_c1 now, as long as
    // no vertex has moved more than skin/2 since.
    const int nv = mesh.numVertices();
    const double skin = NEIGHBOR_SKIN;
    if (neighborListValid) {
        double maxMove2 = 0;
        for (int v = 0; v < nv; v++) {
            const Vec3 d = pos[v] - neighborReference[v];
            maxMove2 = std::max(maxMove2, d.dot(d));
        }
        if (maxMove2 < 0.25 * (skin - reserve) * (skin - reserve))
            return;
    }
    const double range = params.lc1 + skin;
    int totalCells = 0;
    for (int m = 0; m < mesh.numMembranes; m++) {
        const int v0 = mesh.membraneVertexBegin[m], v1 = mesh.membraneVertexBegin[m + 1];
        Vec3 lo = pos[v0], hi = pos[v0];
        for (int v = v0; v < v1; v++)
            for (int d = 0; d < 3; d++) {
                lo[d] = std::min(lo[d], pos[v][d]);
                hi[d] = std::max(hi[d], pos[v][d]);
            }
        // Cells no smaller than the range, and not many more than the vertices.
        double size = range;
        const long long maxCells = 8LL * (v1 - v0) + 1000;
        CellGrid& g = grids[m];
        for (int d = 0; d < 3; d++)
            if (!std::isfinite(hi[d] - lo[d]))
                throw OpenMMException("MembraneForce: membrane " + std::to_string(m) + " has a vertex position that is "
                                      "not finite, or its extent along " + "xyz"[d] + " overflows");
        while (true) {
            // Counted in doubles: a membrane spread over a huge extent (damaged positions) must not overflow an int.
            const double cx = std::floor((hi[0] - lo[0]) / size) + 1, cy = std::floor((hi[1] - lo[1]) / size) + 1,
                         cz = std::floor((hi[2] - lo[2]) / size) + 1;
            if (cx * cy * cz <= (double) maxCells) {
                g.nx = (int) cx;
                g.ny = (int) cy;
                g.nz = (int) cz;
                break;
            }
            size *= 1.25; // (a finite extent of up to 1e308 nm takes at most ~3200 rounds)
        }
        g.origin = lo;
        g.inverseSize = 1.0 / size;
        g.offset = totalCells;
        totalCells += g.nx * g.ny * g.nz;
        for (int v = v0; v < v1; v++) {
            const Vec3 x = (pos[v] - lo) * g.inverseSize;
            const int ix = std::min((int) x[0], g.nx - 1), iy = std::min((int) x[1], g.ny - 1), iz = std::min((int) x[2], g.nz - 1);
            vertexCell[v] = g.offset + (iz * g.ny + iy) * g.nx + ix;
        }
    }
    // Counting sort of the vertices by cell, each cell listing its vertices in increasing order.
    cellStart.assign(totalCells + 1, 0);
    for (int v = 0; v < nv; v++)
        cellStart[vertexCell[v] + 1]++;
    for (int c = 0; c < totalCells; c++)
        cellStart[c + 1] += cellStart[c];
    cellCursor.assign(cellStart.begin(), cellStart.end() - 1);
    for (int v = 0; v < nv; v++)
        cellVertices[cellCursor[vertexCell[v]]++] = v;
    // The pairs (i, j > i) within range, by i.
    const double range2 = range * range;
    neighborStart.assign(nv + 1, 0);
    neighbors.clear();
    for (int i = 0; i < nv; i++) {
        const CellGrid& g = grids[mesh.vertexMembrane[i]];
        const int local = vertexCell[i] - g.offset;
        const int ix = local % g.nx, iy = (local / g.nx) % g.ny, iz = local / (g.nx * g.ny);
        for (int z = std::max(iz - 1, 0); z <= std::min(iz + 1, g.nz - 1); z++)
            for (int y = std::max(iy - 1, 0); y <= std::min(iy + 1, g.ny - 1); y++) {
                const int row = g.offset + (z * g.ny + y) * g.nx;
                const int first = cellStart[row + std::max(ix - 1, 0)], last = cellStart[row + std::min(ix + 1, g.nx - 1) + 1];
                for (int k = first; k < last; k++) {
                    const int j = cellVertices[k];
                    if (j > i) {
                        const Vec3 d = pos[i] - pos[j];
                        if (d.dot(d) < range2)
                            neighbors.push_back(j);
                    }
                }
            }
        // In increasing order: the sums over the list then do not depend on when or where it was built.
        std::sort(neighbors.begin() + neighborStart[i], neighbors.end());
        neighborStart[i + 1] = (int) neighbors.size();
    }
    neighborReference = pos;
    neighborListValid = true;
}

double MembraneCalculator::repulsionTerms(int v0, int v1, Vec3* force, long long* overlapping, TetherPart part) const {
    if (params.tetherEnergy == 0)
        return 0;
    const double end = part == TetherPart::Fast ? params.lmin + fastZone(false) : params.lc1;
    const double lc1Squared = end * end;
    double energy = 0;
    for (int i = v0; i < v1; i++) {
        const Vec3 pi = pos[i];
        Vec3 fi;
        for (int k = neighborStart[i]; k < neighborStart[i + 1]; k++) {
            const int j = neighbors[k];
            const Vec3 d = pi - pos[j];
            const double r2 = d.dot(d);
            if (r2 >= lc1Squared)
                continue;
            const double r = std::sqrt(r2);
            if (r <= params.lmin) {
                if (*overlapping < 0)
                    *overlapping = (long long) i * mesh.numVertices() + j;
                energy = INF;
                continue;
            }
            double dUdr;
            double u = tetherRepulsion(r, params, dUdr);
            takePart(part, r - params.lmin, 1.0, fastZone(false), u, dUdr);
            energy += u;
            if (force) {
                const Vec3 f = d * (-dUdr / r);
                fi += f;
                force[j] -= f;
            }
        }
        if (force)
            force[i] += fi;
    }
    return energy;
}

std::string MembraneCalculator::pairMessage(long long pair, bool tether) const {
    const int nv = mesh.numVertices();
    return pairMessage(mesh.particles[pair / nv], mesh.particles[pair % nv], tether);
}

std::string MembraneCalculator::pairMessage(int i, int j, bool tether) const {
    std::stringstream s;
    s << "MembraneForce: particles " << i << " and " << j << " of a membrane are ";
    if (tether)
        s << "bonded and at least lmax = " << params.lmax << " nm apart";
    else
        s << "at most lmin = " << params.lmin << " nm apart";
    s << ": the energy is infinite (the time step is too large, or the mesh does not fit the tether lengths)";
    return s.str();
}

void MembraneCalculator::failPair(long long pair, bool tether) const {
    throw OpenMMException(pairMessage(pair, tether));
}

int MembraneCalculator::numParts() const {
    return std::max(1, std::min(MAX_PARTS, mesh.numVertices() / VERTICES_PER_PART));
}

void MembraneCalculator::forEachPart(Executor& threads, const std::function<void(int)>& fn) const {
    const int parts = numParts();
    Executor serial;
    Executor& executor = parts > 1 ? threads : serial;
    const int numThreads = executor.numThreads();
    executor.run([&](int k) {
        int first, last;
        Executor::splitRange(parts, numThreads, k, first, last);
        for (int q = first; q < last; q++)
            fn(q);
    });
}

void MembraneCalculator::addPartForces(std::vector<Vec3>& forces) const {
    const int parts = numParts();
    for (int v = 0; v < mesh.numVertices(); v++) {
        Vec3 f = partForces[0][v];
        for (int q = 1; q < parts; q++)
            f += partForces[q][v];
        forces[mesh.particles[v]] += f;
    }
}

double MembraneCalculator::computeTethers(const std::vector<Vec3>& positions, std::vector<Vec3>& forces,
                                          Executor& threads, std::string* failure) {
    if (params.tetherEnergy == 0)
        return 0;
    gatherPositions(positions);
    updateNeighborList();
    const int parts = numParts();
    const int nv = mesh.numVertices(), ne = mesh.numEdges();
    if ((int) partForces.size() < parts)
        partForces.resize(parts);
    std::vector<double> energy(parts, 0);
    std::vector<long long> overstretched(parts, -1), overlapping(parts, -1);
    forEachPart(threads, [&](int q) {
        partForces[q].assign(nv, Vec3());
        int begin, end;
        Executor::splitRange(ne, parts, q, begin, end);
        energy[q] = tetherTerms(begin, end, partForces[q].data(), &overstretched[q], TetherPart::Fast);
        Executor::splitRange(nv, parts, q, begin, end);
        energy[q] += repulsionTerms(begin, end, partForces[q].data(), &overlapping[q], TetherPart::Fast);
    });
    double total = 0;
    for (int q = 0; q < parts; q++) {
        total += energy[q];
        if (failure != nullptr && overstretched[q] >= 0)
            *failure = pairMessage(overstretched[q], true);
        else if (failure != nullptr && overlapping[q] >= 0)
            *failure = pairMessage(overlapping[q], false);
    }
    addPartForces(forces);
    return total;
}

void MembraneCalculator::selectSteep(const std::vector<Vec3>& positions, double margin, std::vector<int>* particles) {
    std::vector<double> margins(positions.size(), margin);
    selectSteep(positions, margins, particles);
}

void MembraneCalculator::selectSteep(const std::vector<Vec3>& positions, std::vector<double>& margins,
                                     std::vector<int>* particles) {
    steepBonds.clear();
    steepPairs.clear();
    clusterBondStart.assign(1, 0);
    clusterPairStart.assign(1, 0);
    clusterParticleStart.assign(1, 0);
    clusterParticles.clear();
    if (params.tetherEnergy == 0)
        return;
    // Each vertex's margin: the largest of its own and its bonded neighbours' (a wall can pass a neighbour's
    // speed on to it within the step).
    const int nv = mesh.numVertices();
    vertexMargin.resize(nv);
    for (int v = 0; v < nv; v++)
        vertexMargin[v] = margins[mesh.particles[v]];
    ringMargin = vertexMargin;
    for (int e = 0; e < mesh.numEdges(); e++) {
        const int a = mesh.edges[2 * e], b = mesh.edges[2 * e + 1];
        ringMargin[a] = std::max(ringMargin[a], vertexMargin[b]);
        ringMargin[b] = std::max(ringMargin[b], vertexMargin[a]);
    }
    double margin = 0;
    for (int v = 0; v < nv; v++) {
        if (!(ringMargin[v] >= 0 && ringMargin[v] < NEIGHBOR_SKIN))
            throw OpenMMException("MembraneForce: internal error (steep-pair margin " + std::to_string(ringMargin[v]) + " nm)");
        margin = std::max(margin, ringMargin[v]);
        margins[mesh.particles[v]] = ringMargin[v];
    }
    gatherPositions(positions);
    // Every pair that can come within l_c1 while the vertices move margin/2 more must be in the list.
    updateNeighborList(margin);
    const double bondStart = params.lmax - fastZone(true), pairEnd = params.lmin + fastZone(false);
    for (int e = 0; e < mesh.numEdges(); e++) {
        const int a = mesh.edges[2 * e], b = mesh.edges[2 * e + 1];
        const double limit = std::max(0.0, bondStart - 0.5 * (ringMargin[a] + ringMargin[b]));
        const Vec3 d = pos[a] - pos[b];
        if (d.dot(d) > limit * limit)
            steepBonds.push_back(e);
    }
    for (int i = 0; i < nv; i++)
        for (int k = neighborStart[i]; k < neighborStart[i + 1]; k++) {
            const int j = neighbors[k];
            const double limit = pairEnd + 0.5 * (ringMargin[i] + ringMargin[j]);
            const Vec3 d = pos[i] - pos[j];
            if (d.dot(d) < limit * limit) {
                steepPairs.push_back(i);
                steepPairs.push_back(j);
            }
        }
    buildSteepClusters();
    if (particles != nullptr)
        particles->insert(particles->end(), clusterParticles.begin(), clusterParticles.end());
}

void MembraneCalculator::buildSteepClusters() {
    // Union-find over the local vertices of the chosen bonds and pairs.
    const int n = mesh.numVertices();
    clusterRoot.resize(n);
    for (int i = 0; i < n; i++)
        clusterRoot[i] = i;
    auto find = [&](int i) {
        while (clusterRoot[i] != i) {
            clusterRoot[i] = clusterRoot[clusterRoot[i]];
            i = clusterRoot[i];
        }
        return i;
    };
    auto unite = [&](int i, int j) {
        i = find(i);
        j = find(j);
        if (i != j)
            clusterRoot[std::max(i, j)] = std::min(i, j);
    };
    for (int e : steepBonds)
        unite(mesh.edges[2 * e], mesh.edges[2 * e + 1]);
    for (size_t k = 0; k < steepPairs.size(); k += 2)
        unite(steepPairs[k], steepPairs[k + 1]);
    // Number the clusters by their smallest vertex, in vertex order.
    clusterIndex.assign(n, -1);
    std::vector<char>& used = clusterUsed;
    used.assign(n, 0);
    for (int e : steepBonds)
        used[mesh.edges[2 * e]] = used[mesh.edges[2 * e + 1]] = 1;
    for (int i : steepPairs)
        used[i] = 1;
    int numClusters = 0;
    for (int i = 0; i < n; i++)
        if (used[i] && clusterIndex[find(i)] < 0)
            clusterIndex[find(i)] = numClusters++;
    // Counting sorts of the vertices, bonds and pairs by cluster (stable: each stays in its order).
    auto group = [&](std::vector<int>& items, int width, auto clusterOf, std::vector<int>& start) {
        start.assign(numClusters + 1, 0);
        const int count = (int) items.size() / width;
        for (int k = 0; k < count; k++)
            start[clusterOf(&items[width * k]) + 1]++;
        for (int c = 0; c < numClusters; c++)
            start[c + 1] += start[c];
        clusterScratch.resize(items.size());
        std::vector<int>& cursor = clusterCursor;
        cursor.assign(start.begin(), start.end() - 1);
        for (int k = 0; k < count; k++) {
            const int slot = cursor[clusterOf(&items[width * k])]++;
            for (int w = 0; w < width; w++)
                clusterScratch[width * slot + w] = items[width * k + w];
        }
        items.swap(clusterScratch);
    };
    group(steepBonds, 1, [&](const int* e) { return clusterIndex[find(mesh.edges[2 * *e])]; }, clusterBondStart);
    group(steepPairs, 2, [&](const int* p) { return clusterIndex[find(p[0])]; }, clusterPairStart);
    std::vector<int>& vertices = clusterVertices;
    vertices.clear();
    for (int i = 0; i < n; i++)
        if (used[i])
            vertices.push_back(i);
    group(vertices, 1, [&](const int* i) { return clusterIndex[find(*i)]; }, clusterParticleStart);
    clusterParticles.resize(vertices.size());
    for (size_t k = 0; k < vertices.size(); k++)
        clusterParticles[k] = mesh.particles[vertices[k]];
    // System particles ascending within each cluster (the local order need not be the System's).
    for (int c = 0; c < numClusters; c++)
        std::sort(clusterParticles.begin() + clusterParticleStart[c], clusterParticles.begin() + clusterParticleStart[c + 1]);
}

void MembraneCalculator::getSteepCluster(int cluster, std::vector<int>& particles) const {
    particles.assign(clusterParticles.begin() + clusterParticleStart[cluster],
                     clusterParticles.begin() + clusterParticleStart[cluster + 1]);
}

double MembraneCalculator::computeSteepTethers(const std::vector<Vec3>& positions, std::vector<Vec3>& forces,
                                               std::string* failure, int cluster) const {
    if (params.tetherEnergy == 0)
        return 0;
    const double bondStart = params.lmax - fastZone(true), pairEnd = params.lmin + fastZone(false);
    double energy = 0;
    auto fail = [&](int i, int j, bool tether) {
        if (failure != nullptr && failure->empty())
            *failure = pairMessage(mesh.particles[i], mesh.particles[j], tether);
        energy = INF;
    };
    const bool all = cluster < 0;
    const int b0 = all ? 0 : clusterBondStart[cluster], b1 = all ? (int) steepBonds.size() : clusterBondStart[cluster + 1];
    const int q0 = all ? 0 : clusterPairStart[cluster], q1 = all ? (int) steepPairs.size() / 2 : clusterPairStart[cluster + 1];
    for (int k = b0; k < b1; k++) {
        const int e = steepBonds[k];
        const int i = mesh.edges[2 * e], j = mesh.edges[2 * e + 1];
        const int pi = mesh.particles[i], pj = mesh.particles[j];
        const Vec3 d = positions[pi] - positions[pj];
        const double r2 = d.dot(d);
        if (r2 <= bondStart * bondStart)
            continue;
        const double r = std::sqrt(r2);
        if (r >= params.lmax) {
            fail(i, j, true);
            continue;
        }
        double dUdr;
        double u = tetherAttraction(r, params, dUdr);
        takePart(TetherPart::Fast, params.lmax - r, -1.0, fastZone(true), u, dUdr);
        energy += u;
        const Vec3 f = d * (-dUdr / r);
        forces[pi] += f;
        forces[pj] -= f;
    }
    for (int q = q0; q < q1; q++) {
        const int i = steepPairs[2 * q], j = steepPairs[2 * q + 1];
        const int pi = mesh.particles[i], pj = mesh.particles[j];
        const Vec3 d = positions[pi] - positions[pj];
        const double r2 = d.dot(d);
        if (r2 >= pairEnd * pairEnd)
            continue;
        const double r = std::sqrt(r2);
        if (r <= params.lmin) {
            fail(i, j, false);
            continue;
        }
        double dUdr;
        double u = tetherRepulsion(r, params, dUdr);
        takePart(TetherPart::Fast, r - params.lmin, 1.0, fastZone(false), u, dUdr);
        energy += u;
        const Vec3 f = d * (-dUdr / r);
        forces[pi] += f;
        forces[pj] -= f;
    }
    return energy;
}

double MembraneCalculator::compute(const std::vector<Vec3>& positions, std::vector<Vec3>* forces, Executor& threads,
                                   TetherPart part) {
    gatherPositions(positions);
    // The parts (numParts(): by the membrane's size alone) go to the threads; one part runs inline.
    const int parts = numParts();
    const int nv = mesh.numVertices(), nt = mesh.numTriangles(), ne = mesh.numEdges();
    forEachPart(threads, [&](int q) {
        int begin, end;
        Executor::splitRange(nt, parts, q, begin, end);
        triangleStage(begin, end);
    });
    std::vector<double> bending(parts, 0), tether(parts, 0), repulsion(parts, 0);
    forEachPart(threads, [&](int q) {
        int begin, end;
        Executor::splitRange(nv, parts, q, begin, end);
        bending[q] = vertexStage(begin, end);
    });
    finishTotals();
    if (params.tetherEnergy != 0)
        updateNeighborList();
    if (forces && (int) partForces.size() < parts)
        partForces.resize(parts);
    std::vector<long long> overstretched(parts, -1), overlapping(parts, -1);
    forEachPart(threads, [&](int q) {
        Vec3* buffer = nullptr;
        int begin, end;
        if (forces) {
            partForces[q].assign(nv, Vec3());
            buffer = partForces[q].data();
            Executor::splitRange(nt, parts, q, begin, end);
            triangleForces(begin, end, buffer);
        }
        Executor::splitRange(ne, parts, q, begin, end);
        tether[q] = tetherTerms(begin, end, buffer, &overstretched[q], part);
        Executor::splitRange(nv, parts, q, begin, end);
        repulsion[q] = repulsionTerms(begin, end, buffer, &overlapping[q], part);
    });
    double energy = 0;
    for (int m = 0; m < mesh.numMembranes; m++)
        energy += areaEnergy(m) + volumeEnergy(m);
    for (int q = 0; q < parts; q++)
        energy += bending[q] + tether[q] + repulsion[q];
    if (forces) {
        for (int q = 0; q < parts; q++) {
            if (overstretched[q] >= 0)
                failPair(overstretched[q], true);
            if (overlapping[q] >= 0)
                failPair(overlapping[q], false);
        }
        addPartForces(*forces);
    }
    return energy;
}

std::vector<MembraneMeasurements> MembraneCalculator::measure(const std::vector<Vec3>& positions) {
    gatherPositions(positions);
    triangleStage(0, mesh.numTriangles());
    finishTotals();
    if (params.tetherEnergy != 0)
        updateNeighborList();
    std::vector<MembraneMeasurements> result(mesh.numMembranes);
    for (int m = 0; m < mesh.numMembranes; m++) {
        MembraneMeasurements& r = result[m];
        long long ignored = -1;
        r.area = membraneArea[m];
        r.volume = membraneVolume[m];
        r.bendingEnergy = vertexStage(mesh.membraneVertexBegin[m], mesh.membraneVertexBegin[m + 1]);
        r.tetherEnergy = tetherTerms(mesh.membraneEdgeBegin[m], mesh.membraneEdgeBegin[m + 1], nullptr, &ignored);
        r.repulsionEnergy = repulsionTerms(mesh.membraneVertexBegin[m], mesh.membraneVertexBegin[m + 1], nullptr, &ignored);
        r.areaEnergy = areaEnergy(m);
        r.volumeEnergy = volumeEnergy(m);
    }
    return result;
}

// ---- Monte Carlo bond flips ----

void MembraneCalculator::triangleAreaVolume(const int* c, double& area, double& volume) const {
    const Vec3 &p0 = pos[c[0]], &p1 = pos[c[1]], &p2 = pos[c[2]];
    const Vec3 n = (p1 - p0).cross(p2 - p0);
    area = 0.5 * std::sqrt(n.dot(n));
    volume = p0.dot(p1.cross(p2)) / 6.0;
}

double MembraneCalculator::vertexBending(int v, const std::vector<std::vector<int>>& around) const {
    // (kappa/2)|L_v|^2/sigma_v from the triangles around v, as in vertexStage() but with the cotangents
    // computed here (the triangulation is changing).
    if (params.kappa == 0)
        return 0;
    Vec3 L;
    double sigma = 0;
    const Vec3& pv = pos[v];
    for (int t : around[v]) {
        const int* c = &mesh.triangles[3 * t];
        const int corner = c[0] == v ? 0 : c[1] == v ? 1 : 2;
        const Vec3& pa = pos[c[(corner + 1) % 3]];
        const Vec3& pb = pos[c[(corner + 2) % 3]];
        // cot at a (opposite bond v-b) and at b (opposite bond v-a).
        const Vec3 av = pv - pa, ab = pb - pa, bv = pv - pb, ba = pa - pb;
        const double cotA = av.dot(ab) / std::sqrt(av.cross(ab).dot(av.cross(ab)));
        const double cotB = bv.dot(ba) / std::sqrt(bv.cross(ba).dot(bv.cross(ba)));
        const Vec3 ra = pv - pa, rb = pv - pb;
        L += ra * (0.5 * cotB) + rb * (0.5 * cotA);
        sigma += 0.125 * (cotB * ra.dot(ra) + cotA * rb.dot(rb));
    }
    return 0.5 * params.kappa * L.dot(L) / sigma;
}

int MembraneCalculator::flipBonds(const std::vector<Vec3>& positions, int attempts, double kT, std::mt19937_64& rng,
                                  FlipVeto* veto) {
    const int ne = mesh.numEdges();
    if (attempts <= 0 || ne == 0)
        return 0;
    gatherPositions(positions);
    triangleStage(0, mesh.numTriangles());
    finishTotals();
    std::vector<double> area(membraneArea), volume(membraneVolume);
    std::vector<std::vector<int>> around(mesh.numVertices());
    for (int t = 0; t < mesh.numTriangles(); t++)
        for (int k = 0; k < 3; k++)
            around[mesh.triangles[3 * t + k]].push_back(t);
    // Each vertex's bending energy for the current triangulation (updated as flips are accepted).
    std::vector<double> bending(mesh.numVertices());
    for (int v = 0; v < mesh.numVertices(); v++)
        bending[v] = vertexBending(v, around);
    auto constraintEnergy = [&](int m, double A, double V) {
        const auto& mp = params.membranes[m];
        double u = 0;
        if (mp.areaStiffness > 0)
            u += 0.5 * mp.areaStiffness * (A - mp.targetArea) * (A - mp.targetArea) / mp.targetArea;
        if (mp.volumeStiffness > 0)
            u += 0.5 * mp.volumeStiffness * (V - mp.targetVolume) * (V - mp.targetVolume) / mp.targetVolume;
        return u;
    };
    auto tether = [&](int a, int b) {
        if (params.tetherEnergy == 0)
            return 0.0;
        const Vec3 d = pos[a] - pos[b];
        const double r = std::sqrt(d.dot(d));
        if (r <= params.lc0)
            return 0.0;
        if (r >= params.lmax)
            return INF;
        double dUdr;
        return tetherAttraction(r, params, dUdr);
    };
    auto remove = [](std::vector<int>& list, int x) {
        for (size_t n = 0; n < list.size(); n++)
            if (list[n] == x) {
                list[n] = list.back();
                list.pop_back();
                return;
            }
    };
    std::uniform_int_distribution<int> pickEdge(0, ne - 1);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    int accepted = 0;
    for (int attempt = 0; attempt < attempts; attempt++) {
        const int e = pickEdge(rng);
        const double u = uniform(rng); // drawn for every attempt, so the stream does not depend on rejections
        const int i = mesh.edges[2 * e], j = mesh.edges[2 * e + 1];
        // The triangles t1 = (i, j, k) and t2 = (j, i, l), i.e. the ones running i->j and j->i.
        int t1 = -1, t2 = -1, k = -1, l = -1;
        for (int t : around[i]) {
            const int* c = &mesh.triangles[3 * t];
            for (int q = 0; q < 3; q++) {
                if (c[q] == i && c[(q + 1) % 3] == j) {
                    t1 = t;
                    k = c[(q + 2) % 3];
                }
                if (c[q] == j && c[(q + 1) % 3] == i) {
                    t2 = t;
                    l = c[(q + 2) % 3];
                }
            }
        }
        if (t1 < 0 || t2 < 0 || k == l)
            continue;
        if (around[i].size() <= 3 || around[j].size() <= 3 || around[k].size() >= 9 || around[l].size() >= 9)
            continue;
        bool bonded = false;
        for (int t : around[k]) {
            const int* c = &mesh.triangles[3 * t];
            if (c[0] == l || c[1] == l || c[2] == l)
                bonded = true;
        }
        if (bonded)
            continue;
        const Vec3 dkl = pos[k] - pos[l];
        if (dkl.dot(dkl) >= params.lmax * params.lmax)
            continue;
        const int m = mesh.triangleMembrane[t1];
        int* c1 = &mesh.triangles[3 * t1];
        int* c2 = &mesh.triangles[3 * t2];
        double a1, v1, a2, v2;
        triangleAreaVolume(c1, a1, v1);
        triangleAreaVolume(c2, a2, v2);
        const double before = bending[i] + bending[j] + bending[k] + bending[l] + tether(i, j) +
                              constraintEnergy(m, area[m], volume[m]);
        // Flip: (i, j, k), (j, i, l) -> (k, i, l), (l, j, k); i leaves t2, j leaves t1, k joins t2, l joins t1.
        const int old1[3] = {c1[0], c1[1], c1[2]}, old2[3] = {c2[0], c2[1], c2[2]};
        c1[0] = k, c1[1] = i, c1[2] = l;
        c2[0] = l, c2[1] = j, c2[2] = k;
        remove(around[i], t2);
        remove(around[j], t1);
        around[k].push_back(t2);
        around[l].push_back(t1);
        double b1, w1, b2, w2;
        triangleAreaVolume(c1, b1, w1);
        triangleAreaVolume(c2, b2, w2);
        const double newArea = area[m] - a1 - a2 + b1 + b2, newVolume = volume[m] - v1 - v2 + w1 + w2;
        const double bi = vertexBending(i, around), bj = vertexBending(j, around), bk = vertexBending(k, around),
                     bl = vertexBending(l, around);
        const double after = bi + bj + bk + bl + tether(k, l) + constraintEnergy(m, newArea, newVolume);
        const double dU = after - before;
        // A flip that would turn the membrane inside out (volume <= 0) is never made: such a state is not a
        // membrane, and excluding it keeps the moves between the remaining states symmetric.
        if (newVolume > 0 && std::isfinite(dU) && (dU <= 0 || u < std::exp(-dU / kT)) &&
            (veto == nullptr || !veto->forbids(pos[i], pos[j], pos[k], pos[l]))) {
            area[m] = newArea;
            volume[m] = newVolume;
            bending[i] = bi, bending[j] = bj, bending[k] = bk, bending[l] = bl;
            mesh.edges[2 * e] = std::min(k, l);
            mesh.edges[2 * e + 1] = std::max(k, l);
            accepted++;
        }
        else {
            for (int q = 0; q < 3; q++) {
                c1[q] = old1[q];
                c2[q] = old2[q];
            }
            remove(around[k], t2);
            remove(around[l], t1);
            around[i].push_back(t2);
            around[j].push_back(t1);
        }
    }
    if (accepted > 0) {
        // Rebuild the indexes (and check the surface is still a closed, oriented manifold).
        std::vector<int> local(mesh.triangles);
        mesh.index(local);
    }
    return accepted;
}
