// Time of one MembraneForce evaluation (energy and forces, all terms on at the paper's parameters) per
// vertex, for icospheres of 642 and 10242 vertices at bond length ~1 nm:
//  - KernelOnly/<N>: the shared physics (MembraneCalculator::compute), serial, without OpenMM around it;
//  - KernelRebuild/<N>: the same with the excluded-volume pair list rebuilt at every call (worst case);
//  - KernelThreads/<threads>/<N>: the same on an OpenMM ThreadPool, as the CPU kernel runs it;
//  - Step/<platform>/<threads>/<N>: one VerletIntegrator step of a Context (one force evaluation plus
//    OpenMM's bookkeeping), which is what a simulation pays;
//  - Step/<platform>NoForce/...: the same step without the force: OpenMM's own share.
// Run: build/bin/MembraneForceBenchmark   (prints time_per_vertex, in seconds with an SI prefix)

#include "CpuVesicleKernels.h"
#include "MembraneTestUtilities.h"
#include "internal/MembraneCalculator.h"
#include "openmm/Context.h"
#include "openmm/System.h"
#include "openmm/VerletIntegrator.h"
#include <benchmark/benchmark.h>
#include <memory>
#include <random>

namespace VesiclePlugin {

/**
 * Runs MembraneCalculator stages on an OpenMM ThreadPool (the calling thread waits): what the CPU kernels
 * would do without SpinningExecutor, for the comparison below.
 */
class ThreadPoolExecutor : public Executor {
public:
    explicit ThreadPoolExecutor(OpenMM::ThreadPool& pool) : pool(pool) {}
    int numThreads() const override { return pool.getNumThreads(); }
    void run(const std::function<void(int)>& fn) override {
        if (pool.getNumThreads() == 1) {
            fn(0); // no hand-off to a worker thread and back
            return;
        }
        pool.execute([&fn](OpenMM::ThreadPool&, int thread) { fn(thread); });
        pool.waitForThreads();
    }

private:
    OpenMM::ThreadPool& pool;
};

}  // namespace VesiclePlugin

using namespace OpenMM;
using namespace VesiclePlugin;
using namespace VesicleTest;

namespace {

struct Vesicle {
    std::vector<Vec3> positions;
    System system;
    MembraneForce* force;
    explicit Vesicle(int subdivisions) {
        std::vector<Triangle> triangles;
        icosphere(subdivisions, positions, triangles);
        const double radius = 6.64 * std::pow(2.0, subdivisions - 3); // mean bond length ~1 nm
        std::mt19937 rng(1);
        std::uniform_real_distribution<double> u(-0.05, 0.05);
        for (Vec3& p : positions) {
            p = p * radius + Vec3(u(rng), u(rng), u(rng));
            system.addParticle(1.0);
        }
        force = new MembraneForce();
        for (const Triangle& t : triangles)
            force->addTriangle(t[0], t[1], t[2]);
        force->setBendingRigidity(20.0);
        force->setTetherParameters(1.0);
        force->setAreaConstraint(1000.0, meshArea(positions, triangles));
        force->setVolumeConstraint(1000.0, 0.9 * meshVolume(positions, triangles));
        system.addForce(force);
    }
};

/** Seconds per vertex per evaluation, printed with an SI prefix (e.g. 180n = 180 ns). */
void reportPerVertex(benchmark::State& state, size_t vertices) {
    state.counters["time_per_vertex"] = benchmark::Counter(
        (double) vertices, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

int subdivisionsFor(int vertices) {
    return vertices == 642 ? 3 : vertices == 2562 ? 4 : 5; // 10 4^n + 2 vertices
}

void KernelOnly(benchmark::State& state) {
    Vesicle v(subdivisionsFor(state.range(0)));
    MembraneCalculator calculator;
    calculator.initialize(*v.force, (int) v.positions.size());
    MembraneCalculator::Executor serial;
    std::vector<Vec3> forces(v.positions.size());
    for (auto _ : state)
        benchmark::DoNotOptimize(calculator.compute(v.positions, &forces, serial));
    reportPerVertex(state, v.positions.size());
}

void KernelRebuild(benchmark::State& state) {
    // Worst case: vertex 0 jumps by 0.2 nm (more than half the pair-list skin) at every call.
    Vesicle v(subdivisionsFor(state.range(0)));
    MembraneCalculator calculator;
    calculator.initialize(*v.force, (int) v.positions.size());
    MembraneCalculator::Executor serial;
    std::vector<Vec3> forces(v.positions.size()), moved = v.positions;
    moved[0] += Vec3(0.2, 0, 0);
    bool flip = false;
    for (auto _ : state) {
        benchmark::DoNotOptimize(calculator.compute(flip ? moved : v.positions, &forces, serial));
        flip = !flip;
    }
    reportPerVertex(state, v.positions.size());
}

void KernelThreads(benchmark::State& state) {
    Vesicle v(subdivisionsFor(state.range(1)));
    MembraneCalculator calculator;
    calculator.initialize(*v.force, (int) v.positions.size());
    ThreadPool pool((int) state.range(0));
    ThreadPoolExecutor executor(pool);
    std::vector<Vec3> forces(v.positions.size());
    for (auto _ : state)
        benchmark::DoNotOptimize(calculator.compute(v.positions, &forces, executor));
    reportPerVertex(state, v.positions.size());
}

void Step(benchmark::State& state, const char* platform, bool withMembrane) {
    loadPlugins();
    Vesicle v(subdivisionsFor(state.range(1)));
    if (!withMembrane)
        v.system.removeForce(0); // the cost of an OpenMM step without our force, for comparison
    VerletIntegrator integrator(1e-6); // tiny step: the configuration stays the same
    std::map<std::string, std::string> properties;
    if (std::string(platform) == "CPU")
        properties["Threads"] = std::to_string(state.range(0));
    Context context(v.system, integrator, Platform::getPlatformByName(platform), properties);
    context.setPositions(v.positions);
    integrator.step(1);
    for (auto _ : state)
        integrator.step(1);
    reportPerVertex(state, v.positions.size());
}

} // namespace

BENCHMARK(KernelOnly)->Arg(642)->Arg(10242)->Unit(benchmark::kMicrosecond);
BENCHMARK(KernelRebuild)->Arg(642)->Arg(10242)->Unit(benchmark::kMicrosecond);
BENCHMARK(KernelThreads)->Args({1, 642})->Args({1, 10242})->Args({2, 642})->Args({2, 10242})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(Step, Reference, "Reference", true)->Args({1, 642})->Args({1, 10242})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(Step, CPU, "CPU", true)->Args({1, 642})->Args({1, 10242})->Args({2, 642})->Args({2, 10242})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(Step, ReferenceNoForce, "Reference", false)->Args({1, 642})->Args({1, 10242})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_CAPTURE(Step, CPUNoForce, "CPU", false)->Args({1, 642})->Args({1, 10242})->Args({2, 642})->Args({2, 10242})
    ->Unit(benchmark::kMicrosecond)->UseRealTime();
BENCHMARK_MAIN();
