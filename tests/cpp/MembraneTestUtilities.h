#ifndef VESICLE_MEMBRANE_TEST_UTILITIES_H_
#define VESICLE_MEMBRANE_TEST_UTILITIES_H_

// Helpers shared by the platform tests: an icosphere, an independent bending-energy computation, and
// loading the plugins.

#include "MembraneForce.h"
#include "openmm/Platform.h"
#include "openmm/Vec3.h"
#include <array>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace VesicleTest {

using OpenMM::Vec3;
typedef std::array<int, 3> Triangle;

/**
 * Load OpenMM's plugins and ours (VESICLE_PLUGIN_DIR and VESICLE_OPENMM_PLUGINS_DIR are set by CMake). OpenMM's come
 * from OPENMM_PLUGIN_DIR when it is set, else from the folder found at build time: an OpenMM built from source looks
 * by default in /usr/local/openmm/lib/plugins, not in its own prefix (Debian's default is the folder found).
 */
inline void loadPlugins() {
    static bool loaded = false;
    if (!loaded) {
        OpenMM::Platform::loadPluginsFromDirectory(std::getenv("OPENMM_PLUGIN_DIR") != nullptr
                                                       ? OpenMM::Platform::getDefaultPluginsDirectory()
                                                       : std::string(VESICLE_OPENMM_PLUGINS_DIR));
        OpenMM::Platform::loadPluginsFromDirectory(VESICLE_PLUGIN_DIR);
        loaded = true;
    }
}

/** Icosahedron subdivided n times, vertices projected on the unit sphere, triangles counterclockwise from outside. */
inline void icosphere(int subdivisions, std::vector<Vec3>& vertices, std::vector<Triangle>& triangles) {
    const double t = (1.0 + std::sqrt(5.0)) / 2.0;
    vertices = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    triangles = {{0, 11, 5}, {0, 5, 1}, {0, 1, 7}, {0, 7, 10}, {0, 10, 11}, {1, 5, 9}, {5, 11, 4},
                 {11, 10, 2}, {10, 7, 6}, {7, 1, 8}, {3, 9, 4}, {3, 4, 2}, {3, 2, 6}, {3, 6, 8},
                 {3, 8, 9}, {4, 9, 5}, {2, 4, 11}, {6, 2, 10}, {8, 6, 7}, {9, 8, 1}};
    for (Vec3& v : vertices)
        v /= std::sqrt(v.dot(v));
    for (int s = 0; s < subdivisions; s++) {
        std::map<std::pair<int, int>, int> midpoint;
        auto middle = [&](int a, int b) {
            auto key = std::make_pair(std::min(a, b), std::max(a, b));
            auto it = midpoint.find(key);
            if (it != midpoint.end())
                return it->second;
            Vec3 m = vertices[a] + vertices[b];
            vertices.push_back(m / std::sqrt(m.dot(m)));
            midpoint[key] = (int) vertices.size() - 1;
            return (int) vertices.size() - 1;
        };
        std::vector<Triangle> refined;
        for (const Triangle& tri : triangles) {
            int a = middle(tri[0], tri[1]), b = middle(tri[1], tri[2]), c = middle(tri[2], tri[0]);
            refined.push_back({tri[0], a, c});
            refined.push_back({tri[1], b, a});
            refined.push_back({tri[2], c, b});
            refined.push_back({a, b, c});
        }
        triangles = refined;
    }
}

/** The distance from p to the triangle abc: to its plane where p projects inside it, else to the nearest edge. */
inline double pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
    auto segment = [&](const Vec3& u, const Vec3& v) {
        const Vec3 e = v - u;
        const double s = std::max(0.0, std::min(1.0, (p - u).dot(e) / e.dot(e)));
        const Vec3 d = p - (u + e * s);
        return std::sqrt(d.dot(d));
    };
    const Vec3 n = (b - a).cross(c - a);
    const double height = (p - a).dot(n) / std::sqrt(n.dot(n));
    const Vec3 q = p - n * ((p - a).dot(n) / n.dot(n)); // p projected onto the plane
    const double s0 = (b - a).cross(q - a).dot(n), s1 = (c - b).cross(q - b).dot(n), s2 = (a - c).cross(q - c).dot(n);
    if (s0 >= 0 && s1 >= 0 && s2 >= 0)
        return std::abs(height);
    return std::min(segment(a, b), std::min(segment(b, c), segment(c, a)));
}

inline double meshArea(const std::vector<Vec3>& x, const std::vector<Triangle>& tris) {
    double area = 0;
    for (const Triangle& t : tris) {
        Vec3 n = (x[t[1]] - x[t[0]]).cross(x[t[2]] - x[t[0]]);
        area += 0.5 * std::sqrt(n.dot(n));
    }
    return area;
}

inline double meshVolume(const std::vector<Vec3>& x, const std::vector<Triangle>& tris) {
    double volume = 0;
    for (const Triangle& t : tris)
        volume += x[t[0]].dot(x[t[1]].cross(x[t[2]])) / 6.0;
    return volume;
}

/**
 * The Gompper–Kroll bending energy written bond by bond, as in docs/model.md section 1, independently of the plugin:
 * for bond ij with triangles (i, j, k) and (j, i, l), sigma_ij = l_ij (cot theta_k + cot theta_l)/2,
 * sigma_i = (1/4) sum_j sigma_ij l_ij, E = (kappa/2) sum_i |sum_j (sigma_ij/l_ij) r_ij|^2 / sigma_i.
 */
inline double bendingEnergyByBonds(const std::vector<Vec3>& x, const std::vector<Triangle>& tris, double kappa) {
    std::map<std::pair<int, int>, int> opposite; // directed edge (i, j) -> the third corner of its triangle
    for (const Triangle& t : tris)
        for (int k = 0; k < 3; k++)
            opposite[{t[k], t[(k + 1) % 3]}] = t[(k + 2) % 3];
    auto cotAt = [&](int k, int i, int j) {
        Vec3 u = x[i] - x[k], v = x[j] - x[k];
        Vec3 c = u.cross(v);
        return 1.0 / std::tan(std::atan2(std::sqrt(c.dot(c)), u.dot(v)));
    };
    std::vector<Vec3> sum(x.size());
    std::vector<double> sigma(x.size(), 0.0);
    for (const auto& entry : opposite) {
        const int i = entry.first.first, j = entry.first.second, k = entry.second;
        const int l = opposite.at({j, i});
        const Vec3 rij = x[i] - x[j];
        const double lij = std::sqrt(rij.dot(rij));
        const double sigmaIJ = lij * (cotAt(k, i, j) + cotAt(l, j, i)) / 2;
        // Each directed edge (i, j) contributes to vertex i once.
        sum[i] += rij * (sigmaIJ / lij);
        sigma[i] += 0.25 * sigmaIJ * lij;
    }
    double energy = 0;
    for (size_t i = 0; i < x.size(); i++)
        energy += 0.5 * kappa * sum[i].dot(sum[i]) / sigma[i];
    return energy;
}

} // namespace VesicleTest

#endif
