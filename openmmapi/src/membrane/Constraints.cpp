/*
 * The global area and volume constraints (docs/model.md section 1), per membrane:
 *     A = sum of the triangle areas, V = (1/6) sum_t r_1 . (r_2 x r_3) (positive for outward triangles),
 *     U_A = k_A (A - A0)^2 / (2 A0), U_V = k_V (V - V0)^2 / (2 V0).
 * finishTotals sums A and V and keeps dU/dA and dU/dV for the triangle pass (membrane/Bending.cpp) that adds their
 * gradients; a membrane of volume <= 0 (triangles oriented inward) is an error.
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
void MembraneCalculator::triangleAreaVolume(const int* c, double& area, double& volume) const {
    const Vec3 &p0 = pos[c[0]], &p1 = pos[c[1]], &p2 = pos[c[2]];
    const Vec3 n = (p1 - p0).cross(p2 - p0);
    area = 0.5 * std::sqrt(n.dot(n));
    volume = p0.dot(p1.cross(p2)) / 6.0;
}
