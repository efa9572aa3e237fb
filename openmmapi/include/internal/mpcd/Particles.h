/*
 * Particles.h -- a non-owning structure-of-arrays view of point particles.
 *
 * Positions x,y,z (nm), velocities vx,vy,vz (nm/ps), masses (amu) either one
 * uniform value (the MPCD solvent, mass m) or one per particle (solutes such as
 * membrane vertices, which join the collisions with their own mass; docs/model.md
 * section 4). The arrays belong to the caller; the MPCD functions only read and
 * write through this view and never allocate.
 */
#ifndef VESICLE_MPCD_PARTICLES_H_
#define VESICLE_MPCD_PARTICLES_H_

#include <vector>

namespace VesiclePlugin {
namespace mpcd {

struct ParticleArrays {
    double* x = nullptr;
    double* y = nullptr;
    double* z = nullptr;
    double* vx = nullptr;
    double* vy = nullptr;
    double* vz = nullptr;
    const double* mass = nullptr;  ///< per-particle masses (amu), or nullptr: all uniformMass
    double uniformMass = 1.0;      ///< amu, used when mass == nullptr
    int count = 0;

    double massOf(int i) const { return mass ? mass[i] : uniformMass; }
};

/** Owning storage for a particle set (convenience for tests and drivers). */
struct ParticleStorage {
    std::vector<double> x, y, z, vx, vy, vz, mass;
    double uniformMass = 1.0;

    void resize(int n) {
        x.resize(n); y.resize(n); z.resize(n);
        vx.resize(n); vy.resize(n); vz.resize(n);
    }
    int size() const { return int(x.size()); }
    ParticleArrays view() {
        ParticleArrays p;
        p.x = x.data(); p.y = y.data(); p.z = z.data();
        p.vx = vx.data(); p.vy = vy.data(); p.vz = vz.data();
        p.mass = mass.empty() ? nullptr : mass.data();
        p.uniformMass = uniformMass;
        p.count = size();
        return p;
    }
};

}  // namespace mpcd
}  // namespace VesiclePlugin

#endif
