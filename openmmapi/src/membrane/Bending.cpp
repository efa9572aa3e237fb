/*
 * Bending (docs/model.md section 1): the Gompper-Kroll discretization of (kappa/2) int (C1 + C2)^2 dS,
 *     E_bend = (kappa/2) sum_i (1/sigma_i) |sum_j (sigma_ij / l_ij) r_ij|^2,
 * sigma_ij = l_ij (cot theta_1 + cot theta_2)/2 and sigma_i = (1/4) sum_j sigma_ij l_ij, with its exact gradient;
 * the per-triangle pass that turns it into forces also adds the gradients of the area and volume constraints
 * (membrane/Constraints.cpp computes their factors). vertexBending is one vertex's term, for the bond flips.
 */
#include "internal/MembraneCalculator.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

using namespace VesiclePlugin;
using OpenMM::OpenMMException;
using OpenMM::Vec3;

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
