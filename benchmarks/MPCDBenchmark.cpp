// MPCD solvent speed and the independence of a membrane MD sub-step from the solvent size.
//  - Collision/<platform>/<threads>/<cells per edge>/<sheared>: one streaming + SRD collision per step (h = dt),
//    n = 10, thermostat on, at rest (0) or in Lees-Edwards shear at gamma* = 0.5 of the papers' vesicle (1: 0.5/86
//    per ps, the shear runs' case, with the stress measurement they make); reports particle updates per second (one
//    update = one particle streamed and collided once).
//  - SubStep/<box edge>: one velocity-Verlet step of a 642-vertex membrane between collisions (h = 20 dt, the
//    collision steps untimed), in boxes of 16^3 and 48^3 cells at n = 10 (4.1e4 and 1.1e6 solvent particles).
// Run: build/bin/MPCDBenchmark

#include "MPCDIntegrator.h"
#include "MembraneTestUtilities.h"
#include "openmm/Context.h"
#include "openmm/System.h"
#include <benchmark/benchmark.h>
#include <cmath>
#include <memory>

using namespace OpenMM;
using namespace VesiclePlugin;
using namespace VesicleTest;

namespace {

void Collision(benchmark::State& state, const char* platform) {
    loadPlugins();
    const int threads = (int) state.range(0);
    const double L = (double) state.range(1);
    const bool sheared = state.range(2) != 0;
    System system;
    system.setDefaultPeriodicBoxVectors(Vec3(L, 0, 0), Vec3(0, L, 0), Vec3(0, 0, L));
    system.addParticle(0.0);
    MPCDIntegrator integrator(1.0, 0.1, 130.0 * M_PI / 180.0, 0.1);
    integrator.setThermostat(true);
    integrator.setRandomNumberSeed(1);
    if (sheared)
        integrator.setShearRate(0.5 / 86.0);
    std::map<std::string, std::string> properties;
    if (std::string(platform) == "CPU")
        properties["Threads"] = std::to_string(threads);
    Context context(system, integrator, Platform::getPlatformByName(platform), properties);
    context.setPositions(std::vector<Vec3>(1));
    integrator.step(2);
    for (auto _ : state)
        integrator.step(1);
    state.counters["updates_per_s"] = benchmark::Counter((double) integrator.getNumSolventParticles(),
                                                         benchmark::Counter::kIsIterationInvariantRate);
}

void SubStep(benchmark::State& state) {
    // A 642-vertex membrane in boxes of 16^3 and 48^3 cells at n = 10 (4.1e4 and 1.1e6 solvent particles),
    // h = 0.1 ps, dt = h/20: only the 19 MD steps between collisions are timed. Between collisions the solvent
    // near the membrane streams with each step (it bounces from the membrane); the rest waits for the collision.
    loadPlugins();
    std::vector<Vec3> vertices;
    std::vector<Triangle> triangles;
    icosphere(3, vertices, triangles);
    const double L = (double) state.range(0);
    System system;
    system.setDefaultPeriodicBoxVectors(Vec3(L, 0, 0), Vec3(0, L, 0), Vec3(0, 0, L));
    MembraneForce* force = new MembraneForce();
    std::vector<Vec3> positions;
    for (const Vec3& v : vertices) {
        system.addParticle(1.0);
        positions.push_back(v * 6.64 + Vec3(L / 2, L / 2, L / 2));
    }
    for (const Triangle& t : triangles)
        force->addTriangle(t[0], t[1], t[2]);
    force->setBendingRigidity(20.0);
    force->setTetherParameters(1.0);
    system.addForce(force);
    MPCDIntegrator integrator(1.0, 0.1, 130.0 * M_PI / 180.0, 0.005);
    integrator.setRandomNumberSeed(1);
    Context context(system, integrator, Platform::getPlatformByName("CPU"), {{"Threads", "1"}});
    context.setPositions(positions);
    integrator.step(20);
    int phase = 0; // steps since the last collision
    for (auto _ : state) {
        if (phase == 19) {
            state.PauseTiming();
            integrator.step(1); // the collision step
            phase = 0;
            state.ResumeTiming();
        }
        integrator.step(1);
        phase++;
    }
    state.counters["solvent"] = integrator.getNumSolventParticles();
}

} // namespace

BENCHMARK_CAPTURE(Collision, Reference, "Reference")->Args({1, 32, 0})->Args({1, 32, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(Collision, CPU, "CPU")->Args({1, 32, 0})->Args({2, 32, 0})->Args({1, 32, 1})->Args({2, 32, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(SubStep)->Arg(16)->Arg(48)->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_MAIN();
