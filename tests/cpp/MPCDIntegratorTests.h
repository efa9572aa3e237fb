// The physics tests of MPCDIntegrator, compiled once per platform: the including file defines PLATFORM_NAME.

#include "CrossChecks.h"
#include "MPCDIntegrator.h"
#include "MembraneTestUtilities.h"
#include "openmm/Context.h"
#include "openmm/OpenMMException.h"
#include "openmm/State.h"
#include "openmm/System.h"
#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <memory>
#include <sstream>

using namespace OpenMM;
using namespace VesiclePlugin;

namespace {

const double ALPHA = 130.0 * M_PI / 180.0;

/**
 * The statistical tests (temperatures, distributions, profiles, transport) run on the CPU platform only: the Reference
 * platform runs the same solvent code on one thread, and CpuMPCDIntegrator.*BitForBit (TestCpuMembraneForce.cpp)
 * checks that both platforms give the same trajectories bit for bit (bulk, Lees-Edwards, both wall schemes), so a
 * second statistical run would test nothing new.
 */
#define STATISTICAL_TEST_ON_CPU_ONLY()                                                                         \
    if (std::string(PLATFORM_NAME) != "CPU")                                                                    \
        GTEST_SKIP() << "statistical: runs on CPU; CpuMPCDIntegrator.*BitForBit checks Reference = CPU"

/** A solvent box of L^3 cells with the paper's parameters (n = 10, h = 0.1, alpha = 130 deg, kT = 1). */
struct Fluid {
    System system;
    std::unique_ptr<MPCDIntegrator> integrator;
    std::unique_ptr<Context> context;
    Fluid(double L, int stepsPerCollision = 1, int numSolutes = 0, double soluteMass = 5.0) {
        VesicleTest::loadPlugins();
        system.setDefaultPeriodicBoxVectors(Vec3(L, 0, 0), Vec3(0, L, 0), Vec3(0, 0, L));
        system.addParticle(0.0); // a fixed particle: a System needs one
        for (int i = 0; i < numSolutes; i++)
            system.addParticle(soluteMass);
        integrator.reset(new MPCDIntegrator(1.0, 0.1, ALPHA, 0.1 / stepsPerCollision));
        integrator->setRandomNumberSeed(12345);
    }
    Context& make() {
        context.reset(new Context(system, *integrator, Platform::getPlatformByName(PLATFORM_NAME)));
        std::vector<Vec3> x(system.getNumParticles());
        for (size_t i = 0; i < x.size(); i++)
            x[i] = Vec3(0.37 * i, 0.61 * i + 1.1, 0.23 * i + 2.3);
        context->setPositions(x);
        std::vector<Vec3> v(system.getNumParticles());
        for (size_t i = 1; i < v.size(); i++)
            v[i] = Vec3(std::sin(1.0 * i), std::cos(2.0 * i), std::sin(3.0 * i + 1));
        context->setVelocities(v);
        return *context;
    }
    Vec3 totalMomentum() {
        std::vector<double> v = integrator->getSolventVelocities();
        Vec3 p;
        for (size_t i = 0; i < v.size(); i += 3)
            p += Vec3(v[i], v[i + 1], v[i + 2]) * integrator->getSolventMass();
        State st = context->getState(State::Velocities);
        for (int i = 0; i < system.getNumParticles(); i++)
            p += st.getVelocities()[i] * system.getParticleMass(i);
        return p;
    }
    /** Temperature from the solvent's velocities relative to a mean flow vx = rate (z - Lz/2). */
    double temperature(double rate = 0) {
        std::vector<double> x = integrator->getSolventPositions(), v = integrator->getSolventVelocities();
        Vec3 a, b, c;
        system.getDefaultPeriodicBoxVectors(a, b, c);
        const int n = (int) v.size() / 3;
        double sum = 0;
        Vec3 mean;
        for (int i = 0; i < n; i++)
            mean += Vec3(v[3 * i] - rate * (x[3 * i + 2] - 0.5 * c[2]), v[3 * i + 1], v[3 * i + 2]);
        mean /= n;
        for (int i = 0; i < n; i++) {
            Vec3 u(v[3 * i] - rate * (x[3 * i + 2] - 0.5 * c[2]), v[3 * i + 1], v[3 * i + 2]);
            u -= mean;
            sum += u.dot(u);
        }
        return integrator->getSolventMass() * sum / (3.0 * (n - 1));
    }
};

} // namespace

namespace {

/** Least-squares fit v = c0 - c1 x (x = r^2 or s^2) over every particle sample of a block. */
struct ParabolaFit {
    double n = 0, sx = 0, sxx = 0, sv = 0, sxv = 0;
    void add(double x, double v) {
        n++;
        sx += x;
        sxx += x * x;
        sv += v;
        sxv += x * v;
    }
    void solve(double& c0, double& c1) const {
        const double slope = (n * sxv - sx * sv) / (n * sxx - sx * sx);
        c1 = -slope;
        c0 = (sv - slope * sx) / n;
    }
};

struct Stat {
    std::vector<double> values;
    double mean() const {
        double m = 0;
        for (double v : values)
            m += v / values.size();
        return m;
    }
    double error() const {
        const double m = mean();
        double s = 0;
        for (double v : values)
            s += (v - m) * (v - m);
        return std::sqrt(s / (values.size() - 1) / values.size());
    }
};

} // namespace

TEST(MPCDIntegrator, FillsTheBoxAtContextCreation) {
    Fluid f(6.0);
    EXPECT_EQ(f.integrator->getNumSolventParticles(), 0);
    f.make();
    ASSERT_EQ(f.integrator->getNumSolventParticles(), 2160); // n L^3
    std::vector<double> x = f.integrator->getSolventPositions();
    for (double xi : x) {
        EXPECT_GE(xi, 0.0);
        EXPECT_LT(xi, 6.0);
    }
    Vec3 p = f.totalMomentum();
    EXPECT_LT(std::sqrt(p.dot(p)), 1e-10); // the filling removes the net momentum (the solutes are at rest)
    // Maxwell–Boltzmann at kT = 1: the temperature estimate has a relative error sqrt(2/(3N)) = 1.8 %.
    EXPECT_NEAR(f.temperature(), 1.0, 5 * std::sqrt(2.0 / (3 * 2160)));
}

TEST(MPCDIntegrator, CollisionsConserveMomentumAndEnergy) {
    // Streaming and SRD collisions without thermostat, with 20 solutes of mass 5 taking part: the total
    // momentum and kinetic energy of solvent plus solutes are conserved to round-off.
    Fluid f(5.0, 1, 20);
    Context& context = f.make();
    const Vec3 p0 = f.totalMomentum();
    const double e0 = f.integrator->getSolventKineticEnergy() + context.getState(State::Energy).getKineticEnergy();
    f.integrator->step(50);
    EXPECT_EQ(f.integrator->getNumCollisions(), 50);
    const Vec3 p1 = f.totalMomentum();
    const double e1 = f.integrator->getSolventKineticEnergy() + context.getState(State::Energy).getKineticEnergy();
    EXPECT_LT(std::sqrt((p1 - p0).dot(p1 - p0)), 1e-9);
    EXPECT_NEAR(e1, e0, 1e-10 * e0);
    // The solutes took part: their velocities changed.
    EXPECT_NE(context.getState(State::Velocities).getVelocities()[1][0], std::sin(1.0));
}

TEST(MPCDIntegrator, RelaxesToMaxwellBoltzmann) {
    // Start with every solvent speed equal (a delta distribution at kT = 1): collisions make each velocity
    // component Gaussian, <v^4>/<v^2>^2 = 3, while the energy is conserved.
    STATISTICAL_TEST_ON_CPU_ONLY();
    Fluid f(6.0);
    f.make();
    std::vector<double> v = f.integrator->getSolventVelocities();
    for (size_t i = 0; i < v.size(); i += 3) {
        const double s = std::sqrt(v[i] * v[i] + v[i + 1] * v[i + 1] + v[i + 2] * v[i + 2]);
        for (int d = 0; d < 3; d++)
            v[i + d] *= std::sqrt(3.0) / s;
    }
    f.integrator->setSolventVelocities(v);
    f.integrator->step(100);
    v = f.integrator->getSolventVelocities();
    double m2 = 0, m4 = 0;
    for (double vi : v) {
        m2 += vi * vi;
        m4 += vi * vi * vi * vi;
    }
    m2 /= v.size();
    m4 /= v.size();
    // Standard error of the kurtosis estimate for N Gaussian samples: sqrt(24/N) = 0.06.
    EXPECT_NEAR(m4 / (m2 * m2), 3.0, 4 * std::sqrt(24.0 / v.size()));
    EXPECT_NEAR(m2, 1.0, 1e-9); // no thermostat: energy conserved
}

TEST(MPCDIntegrator, ThermostatHoldsTemperatureInShear) {
    // Viscous heating at a shear rate of 0.1/ps; the cell thermostat keeps the temperature at kT.
    STATISTICAL_TEST_ON_CPU_ONLY();
    Fluid f(8.0);
    f.integrator->setShearRate(0.1);
    f.integrator->setThermostat(true);
    f.make();
    double sum = 0;
    const int samples = 40;
    f.integrator->step(100);
    for (int i = 0; i < samples; i++) {
        f.integrator->step(10);
        sum += f.temperature(0.1);
    }
    // 5120 particles: each estimate has a relative error sigma_1 = sqrt(2/(3N)) = 1.1 %. The thermostat draws every
    // cell's relative kinetic energy afresh at each collision, so samples 10 collisions apart are independent (only
    // the few slow flow modes, ~kT each of 3N kT, carry over): sigma = sigma_1/sqrt(40) = 0.18 %, tolerance 4 sigma
    // (0.7 %). A thermostat at 0.98 kT fails.
    const double sigma = std::sqrt(2.0 / (3 * f.integrator->getNumSolventParticles())) / std::sqrt((double) samples);
    EXPECT_NEAR(sum / samples, 1.0, 4 * sigma);
}

TEST(MPCDIntegrator, LeesEdwardsGivesLinearProfile) {
    // Simple shear: <vx>(z) = rate (z - Lz/2), slope and zero at the box centre (docs/model.md section 5).
    STATISTICAL_TEST_ON_CPU_ONLY();
    const double L = 8.0, rate = 0.2;
    Fluid f(L);
    f.integrator->setShearRate(rate);
    f.integrator->setThermostat(true);
    f.make();
    f.integrator->step(200);
    const int bins = 8, blocks = 10;
    Stat slopes, intercepts;
    for (int block = 0; block < blocks; block++) {
        std::vector<double> sum(bins, 0), count(bins, 0);
        for (int i = 0; i < 20; i++) {
            f.integrator->step(5);
            std::vector<double> x = f.integrator->getSolventPositions(), v = f.integrator->getSolventVelocities();
            for (size_t k = 0; k < x.size(); k += 3) {
                const int b = std::min(bins - 1, (int) (x[k + 2] / L * bins));
                sum[b] += v[k];
                count[b]++;
            }
        }
        // Least-squares line through the bin means.
        double sz = 0, sv = 0, szz = 0, szv = 0;
        for (int b = 0; b < bins; b++) {
            const double z = (b + 0.5) * L / bins - 0.5 * L, u = sum[b] / count[b];
            sz += z;
            sv += u;
            szz += z * z;
            szv += z * u;
        }
        const double slope = (bins * szv - sz * sv) / (bins * szz - sz * sz);
        slopes.values.push_back(slope);
        intercepts.values.push_back((sv - slope * sz) / bins);
    }
    // sigma: the standard error of the 10 block means (100 collisions each; the slab velocities' slowest mode, k =
    // 2 pi/L, decays in L^2 rho/(4 pi^2 eta) = 19 collisions, so blocks are nearly independent). A slab mean of 640
    // particles fluctuates by 1/sqrt(640) = 0.04 nm/ps per snapshot, 0.6 % of rate L/2 on the slope over ~25
    // independent snapshots; measured sigma ~0.5 % of the rate. Tolerance 4 sigma, and 4 sigma below
    // 5 % so that a Lees-Edwards velocity jump 5 % short fails. The intercept is the mean velocity relative to the
    // profile, which Lees-Edwards conserves exactly (a crossing changes v_x and z together, v_x - rate z stays): it
    // differs from 0 only through unequal slab counts, sigma ~1e-3 nm/ps (measured); a profile not centred on the
    // box would be off by rate L/2 = 0.8.
    EXPECT_NEAR(slopes.mean(), rate, 4 * slopes.error());
    EXPECT_LT(4 * slopes.error(), 0.05 * rate) << "too noisy to test";
    EXPECT_NEAR(intercepts.mean(), 0.0, 4 * intercepts.error());
    EXPECT_LT(4 * intercepts.error(), 0.01) << "too noisy to test";
    EXPECT_GT(f.integrator->getShearOffset(), 0.0);
}

TEST(MPCDIntegrator, ShearStressGivesTheViscosity) {
    // docs/model.md section 3: n = 10, alpha = 130 deg, h = 0.1 give eta = 0.486 + 8.214 = 8.700 (Kikuchi et al. 2003).
    // 10^3 cells at shear rate 0.1: 600 collisions of equilibration, 8000 measured; the standard error of
    // the mean stress, from 20 block means, is about 1 % of eta.
    STATISTICAL_TEST_ON_CPU_ONLY();
    const double rate = 0.1;
    Fluid f(10.0);
    f.integrator->setShearRate(rate);
    f.integrator->setThermostat(true);
    f.make();
    f.integrator->step(600);
    std::vector<double> blocks;
    for (int b = 0; b < 20; b++) {
        f.integrator->resetShearStress();
        f.integrator->step(400);
        blocks.push_back(f.integrator->getShearStress() / rate);
    }
    double mean = 0, var = 0;
    for (double x : blocks)
        mean += x / blocks.size();
    for (double x : blocks)
        var += (x - mean) * (x - mean) / (blocks.size() - 1);
    const double error = std::sqrt(var / blocks.size());
    EXPECT_LT(error, 0.015 * 8.700) << "too noisy to test";
    EXPECT_NEAR(mean, 8.700, 0.03 * 8.700 + 2 * error);
    double kinetic, collisional;
    EXPECT_EQ(f.integrator->getShearStressParts(kinetic, collisional), 400);
}

TEST(MPCDIntegrator, PoiseuilleFlowHasNoSlip) {
    // docs/model.md section 5: v_z(r) = n m g (R^2 - r^2)/(4 eta) in a capillary, v_x(s) = n m g (H^2 - s^2)/(2 eta)
    // in a slit, with eta = 8.70 (n = 10, alpha = 130 deg, h = 0.1). Radius / half-width 4 nm, g = 0.1 nm/ps^2 (the
    // centre at 0.46 of the thermal speed; wall shear rate 0.23/ps, gamma h = 0.02: Newtonian), 600 collisions to
    // develop the flow (the slowest mode decays as exp(-5.8 eta t/(rho R^2)): e^-19), then 16 blocks of 400 with 40
    // snapshots each. sigma: the standard error of the block values (thermal flow fluctuations, correlated over ~30
    // collisions, dominate); measured at 8 seeds 0.6-1.6 % of the curvature, 0.25-0.5 % of the centre velocity for
    // the wall velocity, with 10 blocks. Curvature within 2 % (the viscosity formula holds within ~1 % at
    // lambda = 0.1 a, docs/model.md section 8; measured means +0.5 %) + 4 sigma, and 4 sigma < 7 %: a 10 % viscosity
    // error fails. The extrapolated wall velocity zero within 1 % of the centre velocity + 4 sigma (a slip length of
    // 0.1 a is 5 %). (At g = 0.05, with 3 % + 3 sigma and 1 % + 3 sigma, 4 seeds in 5 failed: hence g = 0.1, 4 sigma.)
    STATISTICAL_TEST_ON_CPU_ONLY();
    const double eta = 8.700, g = 0.1, W = 4.0;
    for (int geometry : {MPCDIntegrator::Capillary, MPCDIntegrator::Slit}) {
        const bool cylinder = geometry == MPCDIntegrator::Capillary;
        VesicleTest::loadPlugins();
        System system;
        const double Lxy = cylinder ? 11.0 : 6.0, Lz = cylinder ? 6.0 : 10.0;
        system.setDefaultPeriodicBoxVectors(Vec3(Lxy, 0, 0), Vec3(0, Lxy, 0), Vec3(0, 0, Lz));
        system.addParticle(0.0);
        MPCDIntegrator integrator(1.0, 0.1, ALPHA, 0.1);
        integrator.setRandomNumberSeed(21);
        integrator.setThermostat(true);
        if (cylinder) {
            integrator.setCapillary(W);
            integrator.setBodyAcceleration(0, 0, g);
        }
        else {
            integrator.setSlit(W);
            integrator.setBodyAcceleration(g, 0, 0);
        }
        Context context(system, integrator, Platform::getPlatformByName(PLATFORM_NAME));
        context.setPositions(std::vector<Vec3>(1));
        integrator.step(600);
        Stat curvature, wall;
        for (int block = 0; block < 16; block++) {
            ParabolaFit fit;
            for (int sample = 0; sample < 40; sample++) {
                integrator.step(10);
                const std::vector<double> x = integrator.getSolventPositions(), v = integrator.getSolventVelocities();
                for (size_t k = 0; k < x.size(); k += 3) {
                    if (cylinder) {
                        const double dx = x[k] - 0.5 * Lxy, dy = x[k + 1] - 0.5 * Lxy;
                        fit.add(dx * dx + dy * dy, v[k + 2]);
                    }
                    else {
                        const double s = x[k + 2] - 0.5 * Lz;
                        fit.add(s * s, v[k]);
                    }
                }
            }
            double c0, c1;
            fit.solve(c0, c1);
            curvature.values.push_back(c1);
            wall.values.push_back(c0 - c1 * W * W);
        }
        const double expected = 10 * 1.0 * g / ((cylinder ? 4 : 2) * eta), centre = expected * W * W;
        EXPECT_NEAR(curvature.mean(), expected, 0.02 * expected + 4 * curvature.error()) << "geometry " << geometry;
        EXPECT_NEAR(wall.mean(), 0.0, 0.01 * centre + 4 * wall.error()) << "geometry " << geometry;
        EXPECT_LT(4 * curvature.error(), 0.07 * expected) << "too noisy to test";
        EXPECT_LT(4 * wall.error(), 0.04 * centre) << "too noisy to test";
    }
}

TEST(MPCDIntegrator, WallsKeepEveryParticleInside) {
    for (int geometry : {MPCDIntegrator::Capillary, MPCDIntegrator::Slit}) {
        Fluid f(8.0);
        if (geometry == MPCDIntegrator::Capillary)
            f.integrator->setCapillary(2.5);
        else
            f.integrator->setSlit(3.0);
        f.integrator->setBodyAcceleration(0, 0, 0.5);
        if (geometry == MPCDIntegrator::Slit)
            f.integrator->setBodyAcceleration(0.5, 0, 0);
        f.make();
        const int n = f.integrator->getNumSolventParticles();
        EXPECT_NEAR(n, geometry == MPCDIntegrator::Capillary ? 10 * M_PI * 6.25 * 8 : 10 * 6 * 64, 1.0);
        for (int i = 0; i < 20; i++) {
            f.integrator->step(10);
            ASSERT_TRUE(VesicleTest::insideWalls(*f.integrator, Vec3(4, 4, 4),
                                                 VesicleTest::toVec3(f.integrator->getSolventPositions())))
                << "geometry " << geometry << ", after " << 10 * (i + 1) << " steps";
        }
        EXPECT_EQ(f.integrator->getNumSolventParticles(), n);
    }
}

TEST(MPCDIntegrator, WallsHoldTheSystemsParticlesToo) {
    // A vesicle's vertices must not leave a capillary or slit: the System's particles bounce back from the
    // walls like the solvent (no solvent here, no forces: free particles at kT, some placed in the walls' way).
    loadPlugins();
    for (int geometry : {MPCDIntegrator::Capillary, MPCDIntegrator::Slit}) {
        System system;
        system.setDefaultPeriodicBoxVectors(Vec3(8, 0, 0), Vec3(0, 8, 0), Vec3(0, 0, 8));
        std::vector<Vec3> x;
        std::mt19937 rng(5);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        for (int i = 0; i < 200; i++) {
            system.addParticle(1.0);
            // Inside a radius (half-width) of 2: within 0.5 nm of the wall at 2.5.
            Vec3 p(u(rng), u(rng), u(rng));
            x.push_back(geometry == MPCDIntegrator::Capillary ? Vec3(4 + 1.4 * p[0], 4 + 1.4 * p[1], 4 + 4 * p[2])
                                                              : Vec3(4 + 4 * p[0], 4 + 4 * p[1], 4 + 2 * p[2]));
        }
        MPCDIntegrator integrator(1.0, 0.1, ALPHA, 0.005);
        integrator.setSolventDensity(0);
        if (geometry == MPCDIntegrator::Capillary)
            integrator.setCapillary(2.5);
        else
            integrator.setSlit(2.5);
        Context context(system, integrator, Platform::getPlatformByName(PLATFORM_NAME));
        context.setPositions(x);
        context.setVelocitiesToTemperature(10 * 120.272, 3); // fast: every particle meets a wall
        const double kinetic = context.getState(State::Energy).getKineticEnergy();
        for (int block = 0; block < 20; block++) {
            integrator.step(50);
            ASSERT_TRUE(VesicleTest::insideWalls(integrator, Vec3(4, 4, 4),
                                                 context.getState(State::Positions).getPositions()))
                << "geometry " << geometry << ", after " << 50 * (block + 1) << " steps";
        }
        // Bounce-back reverses velocities: the kinetic energy is unchanged (no forces, no collisions).
        EXPECT_NEAR(context.getState(State::Energy).getKineticEnergy(), kinetic, 1e-9 * kinetic);
    }
}

TEST(MPCDIntegrator, CheckpointRestartsBitForBit) {
    Fluid f(5.0, 4, 5);
    f.integrator->setShearRate(0.05);
    f.integrator->setThermostat(true);
    Context& context = f.make();
    f.integrator->step(22); // stops between collisions
    VesicleTest::expectCheckpointContinuesExactly(
        context, [&](int steps) { f.integrator->step(steps); },
        [&]() { return VesicleTest::stateOf(context, f.integrator.get()); }, 37);
}

TEST(MPCDIntegrator, SameSeedSameRun) {
    std::vector<double> runs[2];
    for (int r = 0; r < 2; r++) {
        Fluid f(4.0);
        f.make();
        f.integrator->step(10);
        runs[r] = f.integrator->getSolventVelocities();
    }
    EXPECT_EQ(runs[0], runs[1]);
}

TEST(MPCDIntegrator, BadInputRaises) {
    EXPECT_THROW(MPCDIntegrator(1.0, 0.1, ALPHA, 0.03), OpenMMException);  // h not a multiple of dt
    EXPECT_THROW(MPCDIntegrator(1.0, 0.1, 0.0, 0.01), OpenMMException);   // alpha outside (0, pi]
    EXPECT_THROW(MPCDIntegrator(1.0, 0.1, 3.5, 0.01), OpenMMException);
    EXPECT_THROW(MPCDIntegrator(-1.0, 0.1, ALPHA, 0.01), OpenMMException);
    EXPECT_THROW(MPCDIntegrator(std::nan(""), 0.1, ALPHA, 0.01), OpenMMException);
    MPCDIntegrator integrator(1.0, 0.1, ALPHA, 0.01);
    EXPECT_THROW(integrator.setSolventDensity(-1), OpenMMException);
    EXPECT_THROW(integrator.setBodyAcceleration(std::nan(""), 0, 0), OpenMMException);
    EXPECT_THROW(integrator.setSolventPositions({1.0, 2.0}), OpenMMException);
    integrator.setSolventPositions({1.0, 2.0, 3.0});
    EXPECT_THROW(integrator.setSolventVelocities({1.0, 2.0, 3.0, 4.0, 5.0, 6.0}), OpenMMException);
    integrator.setShearRate(0.1);
    EXPECT_THROW(integrator.setCapillary(2.0), OpenMMException); // shear with walls

    auto contextError = [](double L, std::function<void(MPCDIntegrator&)> configure, Vec3 b = Vec3()) {
        VesicleTest::loadPlugins();
        System system;
        system.setDefaultPeriodicBoxVectors(Vec3(L, 0, 0), b == Vec3() ? Vec3(0, L, 0) : b, Vec3(0, 0, L));
        system.addParticle(1.0);
        MPCDIntegrator integrator(1.0, 0.1, ALPHA, 0.01);
        try {
            configure(integrator);
            Context context(system, integrator, Platform::getPlatformByName(PLATFORM_NAME));
        } catch (const OpenMMException& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    EXPECT_NE(contextError(5.5, [](MPCDIntegrator&) {}).find("integer multiple of the cell size"), std::string::npos);
    EXPECT_NE(contextError(2.0, [](MPCDIntegrator&) {}).find("too small"), std::string::npos);
    EXPECT_NE(contextError(8.0, [](MPCDIntegrator& i) { i.setCapillary(4.0); }).find("capillary radius"), std::string::npos);
    EXPECT_NE(contextError(8.0, [](MPCDIntegrator& i) { i.setSlit(5.0); }).find("half-width"), std::string::npos);
    EXPECT_NE(contextError(8.0, [](MPCDIntegrator& i) {}, Vec3(1, 8, 0)).find("rectangular"), std::string::npos);
    EXPECT_NE(contextError(8.0, [](MPCDIntegrator& i) { i.setSolventPositions({1, 2, std::nan("")}); }), "");
    EXPECT_NE(contextError(8.0, [](MPCDIntegrator& i) { i.setCapillary(2.0); i.setSolventPositions({0.5, 0.5, 1}); })
                  .find("outside the walls"), std::string::npos);
    EXPECT_EQ(contextError(8.0, [](MPCDIntegrator& i) { i.setSolventPositions({1, 2, 3, 4, 5, 6}); }), "");
}

namespace {

/** A 162-vertex membrane (bonds ~1 nm, kappa = 20 kBT, tethers at kBT, bond flips) in a 10^3 solvent box. */
struct VesicleInSolvent {
    std::vector<Vec3> vertices, positions;
    std::vector<VesicleTest::Triangle> triangles;
    System system;
    MembraneForce* force;
    std::unique_ptr<MPCDIntegrator> integrator;
    std::unique_ptr<Context> context;
    VesicleInSolvent(int flipSeed, int solventSeed, bool thermostat, int velocitySeed) {
        VesicleTest::loadPlugins();
        VesicleTest::icosphere(2, vertices, triangles);
        const double L = 10.0;
        system.setDefaultPeriodicBoxVectors(Vec3(L, 0, 0), Vec3(0, L, 0), Vec3(0, 0, L));
        for (const Vec3& v : vertices) {
            system.addParticle(1.0);
            positions.push_back(v * 3.3 + Vec3(5, 5, 5));
        }
        force = new MembraneForce();
        for (const auto& t : triangles)
            force->addTriangle(t[0], t[1], t[2]);
        force->setBendingRigidity(20.0);
        force->setTetherParameters(1.0);
        force->setBondFlips(1.0, 0.5, 20);
        force->setBondFlipSeed(flipSeed);
        system.addForce(force);
        integrator.reset(new MPCDIntegrator(1.0, 0.1, ALPHA, 0.005));
        integrator->setThermostat(thermostat);
        integrator->setRandomNumberSeed(solventSeed);
        context.reset(new Context(system, *integrator, Platform::getPlatformByName(PLATFORM_NAME)));
        context->setPositions(positions);
        context->setVelocitiesToTemperature(120.272, velocitySeed);
    }
};

} // namespace

TEST(MPCDIntegrator, VesicleInSolventStaysWithinTetherLimits) {
    // A vesicle in the solvent at the paper's dt = h/20: plain velocity Verlet steps across the narrow tether
    // walls within a fraction of a ps (measured); the integrator must redo such steps in halves and run on,
    // with the vertices at kT.
    VesicleInSolvent vesicle(2, 4, true, 3);
    MPCDIntegrator& integrator = *vesicle.integrator;
    Context& context = *vesicle.context;
    MembraneForce* force = vesicle.force;
    const std::vector<Vec3>& vertices = vesicle.vertices;
    double kinetic = 0;
    for (int i = 0; i < 20; i++) {
        integrator.step(100); // 0.5 ps
        kinetic += context.getState(State::Energy).getKineticEnergy() / 20;
    }
    EXPECT_GT(integrator.getNumSubdividedSteps(), 0);
    // A checkpoint holds the flipped triangulation and the flips' random state: the run continues exactly.
    VesicleTest::expectCheckpointContinuesExactly(
        context, [&](int steps) { integrator.step(steps); },
        [&]() { return VesicleTest::stateOf(context, &integrator, force); }, 200);
    // Equipartition: 3/2 kT per vertex. 20 samples 0.5 ps (5 collisions) apart of 162 vertices: sigma =
    // sqrt(2/(3 * 162 * 20)) = 1.4 % if independent; measured over 8 seeds: mean 1.018 (the tether sub-steps' small
    // heating, docs/validation.md "Energy and temperature"), spread 1.7 %. Tolerance 4 sigma with sigma = 1.7 %: 6.8 %.
    EXPECT_NEAR(kinetic / (1.5 * vertices.size()), 1.0, 4 * 0.017);
    long long attempted, accepted;
    force->getBondFlipStatistics(context, attempted, accepted);
    EXPECT_GT(accepted, 0);
}

TEST(MPCDIntegrator, MembraneIsImpermeableAndConservesMomentum) {
    // docs/model.md section 4: a 162-vertex vesicle (bonds ~1 nm, kappa = 20 kBT, tethers, bond flips) in the
    // solvent; solvent particles bounce from its moving triangles and give their momentum to the vertices.
    // Over 2000 MD steps (100 collisions) every solvent particle stays on its side (checked per particle every 200
    // steps), and solvent plus membrane keep their total momentum (no thermostat, no walls).
    VesicleInSolvent vesicle(8, 6, false, 5);
    MPCDIntegrator& integrator = *vesicle.integrator;
    Context& context = *vesicle.context;
    MembraneForce* force = vesicle.force;
    auto momentum = [&]() {
        const std::vector<double> v = integrator.getSolventVelocities();
        Vec3 p;
        for (size_t i = 0; i < v.size(); i += 3)
            p += Vec3(v[i], v[i + 1], v[i + 2]);
        const State state = context.getState(State::Velocities); // keep the State alive while reading it
        for (const Vec3& u : state.getVelocities())
            p += u;
        return p;
    };
    const Vec3 p0 = momentum();
    const std::vector<bool> inside0 = VesicleTest::expectEachSolventParticleStaysOnItsSide(context, integrator, *force,
                                                                                           10, 200);
    // Filled uniformly: n times the volume.
    EXPECT_NEAR(std::count(inside0.begin(), inside0.end(), true), 10 * 4.0 / 3.0 * M_PI * 3.3 * 3.3 * 3.3, 150);
    EXPECT_GT(integrator.getNumMembraneBounces(), 1000);
    long long attempted, accepted;
    force->getBondFlipStatistics(context, attempted, accepted);
    EXPECT_GT(accepted, 0);
    const Vec3 dp = momentum() - p0;
    EXPECT_LT(std::sqrt(dp.dot(dp)), 1e-8);
}

#include "internal/MembraneBounce.h"
#include "internal/MembraneCoupling.h"
#include <random>

// Runs the parts one after another in reverse order, as threads may finish in any order.
struct ReversedParts : VesiclePlugin::Executor {
    explicit ReversedParts(int n) : parts(n) {}
    int numThreads() const override { return parts; }
    void run(const std::function<void(int)>& fn) override {
        for (int k = parts - 1; k >= 0; k--)
            fn(k);
    }
    int parts;
};

TEST(MembraneBounce, SameSurfaceOnAnyNumberOfThreads) {
    // A sphere of 642 vertices (1280 triangles, above the threshold for threads) moving and deforming over the
    // step: the grid built in parts must answer every query as the one built on one thread.
    std::vector<Vec3> unit, start, end;
    std::vector<VesicleTest::Triangle> triangles;
    VesicleTest::icosphere(3, unit, triangles);
    std::mt19937 random(5);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    for (const Vec3& v : unit) {
        start.push_back(v * 6.0 + Vec3(10, 9, 8));
        end.push_back(start.back() + Vec3(uniform(random), uniform(random), uniform(random)) * 0.05 + Vec3(0.02, 0, 0));
    }
    std::vector<int> corners;
    for (const VesicleTest::Triangle& t : triangles)
        corners.insert(corners.end(), {t[0], t[1], t[2]});
    ASSERT_GE(corners.size() / 3, 256u);
    VesiclePlugin::MembraneBounce serial;
    serial.setSurface(corners, start, end, 0.005, Vec3(20, 18, 16), 0.5, false, 3);
    VesiclePlugin::MembraneBounce::Scratch a, b;
    for (int parts : {1, 2, 3, 7}) {
        ReversedParts executor(parts);
        VesiclePlugin::MembraneBounce threaded;
        threaded.setSurface(corners, start, end, 0.005, Vec3(20, 18, 16), 0.5, false, 3, &executor);
        std::mt19937 points(parts);
        std::uniform_real_distribution<double> inBox(0.0, 1.0);
        int hits = 0;
        for (int k = 0; k < 3000; k++) {
            const double p[3] = {3 + 14 * inBox(points), 2 + 14 * inBox(points), 1 + 14 * inBox(points)};
            ASSERT_EQ(serial.clearance(p, 0.5, a), threaded.clearance(p, 0.5, b)) << parts << " parts";
            ASSERT_EQ(serial.mayHit(p, 1.2), threaded.mayHit(p, 1.2)) << parts << " parts";
            double p1[3] = {p[0], p[1], p[2]}, v1[3] = {60 * uniform(points), 60 * uniform(points), 60 * uniform(points)};
            double p2[3] = {p[0], p[1], p[2]}, v2[3] = {v1[0], v1[1], v1[2]};
            double t1 = 0, t2 = 0;
            std::vector<VesiclePlugin::MembraneBounce::Contact> c1, c2;
            const int n1 = serial.bounce(p1, v1, t1, a, c1), n2 = threaded.bounce(p2, v2, t2, b, c2);
            ASSERT_EQ(n1, n2) << parts << " parts";
            hits += n1;
            for (int d = 0; d < 3; d++) {
                ASSERT_EQ(p1[d], p2[d]);
                ASSERT_EQ(v1[d], v2[d]);
            }
            ASSERT_EQ(t1, t2);
        }
        // The paths (0.3 nm long at most) meet the shell often enough that the test looks at contacts.
        ASSERT_GT(hits, 20) << parts << " parts";
    }
}

// The clearance is the distance to the nearest triangle (less its 1e-10 nm margin for rounding, at most the cap),
// above the patches' faces and beyond their edges and corners alike, for caps shorter and longer than a grid cell
// (the masks' shortcut covers up to `dilation` cells: a point one or two cells outside the grid can still be
// within a longer cap of a triangle at its edge); mayHit() never misses a point within reach, whether the grid
// has masks for the reach (dilation) or not. Two flat 6 x 6 nm patches of 72 triangles each at z = 5 and 7.5 nm
// (the grid then has cells between them) in a 20 nm box, grid cells of 0.5 nm.
TEST(MembraneBounce, ClearanceIsTheDistanceToTheNearestTriangle) {
    std::vector<Vec3> x;
    std::vector<int> corners;
    const double planes[2] = {5.0, 7.5};
    for (double z : planes) {
        const int first = (int) x.size();
        for (int j = 0; j <= 6; j++)
            for (int i = 0; i <= 6; i++)
                x.push_back(Vec3(2.0 + i, 2.0 + j, z));
        for (int j = 0; j < 6; j++)
            for (int i = 0; i < 6; i++) {
                const int a = first + 7 * j + i, b = a + 1, c = a + 7, d = c + 1;
                corners.insert(corners.end(), {a, b, d, a, d, c});
            }
    }
    // The exact distance to the patches (the rectangle [2, 8]^2 at each z).
    auto distance = [&](const Vec3& p) {
        const double dx = std::max({2.0 - p[0], p[0] - 8.0, 0.0}), dy = std::max({2.0 - p[1], p[1] - 8.0, 0.0});
        const double dz = std::min(std::abs(p[2] - planes[0]), std::abs(p[2] - planes[1]));
        return std::sqrt(dx * dx + dy * dy + dz * dz);
    };
    // What clearance() returns for a point at distance d.
    auto expected = [](double d, double cap) { return d >= cap ? cap : std::max(0.0, d - 1e-10); };
    std::mt19937 random(11);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    for (int dilation : {0, 1, 3}) {
        VesiclePlugin::MembraneBounce surface;
        surface.setSurface(corners, x, x, 1.0, Vec3(20, 20, 20), 0.5, false, dilation);
        VesiclePlugin::MembraneBounce::Scratch scratch;
        for (double cap : {0.15, 0.5, 0.9, 1.4}) {
            for (int k = 0; k < 4000; k++) {
                // Above the interior of the first patch, within 1 nm of it (either side).
                const double above[3] = {3 + 4 * uniform(random), 3 + 4 * uniform(random), 4 + 2 * uniform(random)};
                const double d = std::abs(above[2] - planes[0]);
                ASSERT_NEAR(surface.clearance(above, cap, scratch), expected(d, cap), 1e-12)
                    << "dilation " << dilation << " cap " << cap << " height " << d;
                // Anywhere within 2 nm of the patches' box (beyond an edge or a corner: the nearest point is there).
                const double around[3] = {12 * uniform(random) - 1, 12 * uniform(random) - 1, 3 + 6.5 * uniform(random)};
                const Vec3 p(around[0], around[1], around[2]);
                const double c = surface.clearance(around, cap, scratch);
                ASSERT_NEAR(c, expected(distance(p), cap), 1e-12)
                    << "dilation " << dilation << " cap " << cap << " at " << p[0] << " " << p[1] << " " << p[2];
                // A path of length reach from the point can reach a patch: mayHit must say so.
                const double reach = 1.6 * uniform(random);
                if (distance(p) <= reach)
                    ASSERT_TRUE(surface.mayHit(around, reach)) << "dilation " << dilation << " reach " << reach
                                                               << " distance " << distance(p);
            }
        }
    }
}

// SRD solvent (kT, h, dt, density per cell, seed) in a 14 nm box, coupled to the triangles `corners` at x, and the
// coupling's flip veto ready for flips at x.
struct FlipVetoInSolvent {
    VesiclePlugin::MPCDSolvent solvent;
    VesiclePlugin::MembraneCoupling coupling;
    VesiclePlugin::Executor serial;
    VesiclePlugin::FlipVeto& veto;
    FlipVetoInSolvent(double kT, double h, double dt, double density, int seed, const std::vector<int>& corners,
                      const std::vector<Vec3>& x)
        : veto(coupling.flipVeto(solvent)) {
        MPCDIntegrator integrator(kT, h, 130 * M_PI / 180, dt);
        integrator.setSolventDensity(density);
        integrator.setRandomNumberSeed(seed);
        solvent.initialize(VesiclePlugin::MPCDSettings::fromIntegrator(integrator), Vec3(14, 14, 14), {}, {});
        coupling.beginInterval(solvent, corners, x, false, serial);
        veto.beginFlips(x);
    }
};

// The clearances the near solvent keeps stay lower bounds of the distance to the membrane through bond flips.
// A bumpy 8 x 8 nm patch (vertices 0.35 nm up or down at random) in solvent at kT = 1.7, h = 0.4 ps, so that
// many near particles move farther than the 0.5 nm margin in an interval; every diagonal of the patch is offered
// as a flip to the veto, and after each allowed flip (the corners changed as MPCDStep changes them) every near
// particle's clearance must be at most its exact distance to the triangles then. A flip moves the surface by up to
// its tetrahedron's height (here up to ~0.5 nm), so a clearance from before the flip can overstate the distance.
TEST(MembraneCoupling, ClearancesStayLowerBoundsThroughFlips) {
    std::mt19937 random(17);
    std::uniform_real_distribution<double> uniform(-1.0, 1.0);
    const int n = 9; // vertices per side
    std::vector<Vec3> x;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++)
            x.push_back(Vec3(3.0 + i, 3.0 + j, 7.0 + 0.35 * uniform(random)));
    std::vector<int> corners;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            const int a = n * j + i, b = a + 1, c = a + n, d = c + 1;
            corners.insert(corners.end(), {a, b, d, a, d, c});
        }
    FlipVetoInSolvent patch(1.7, 0.4, 0.02, 10, 3, corners, x);
    VesiclePlugin::MPCDSolvent& solvent = patch.solvent;
    VesiclePlugin::MembraneCoupling& coupling = patch.coupling;
    VesiclePlugin::FlipVeto& veto = patch.veto;
    auto distance = [&](const Vec3& p) {
        double best = INFINITY;
        for (size_t t = 0; t < corners.size(); t += 3)
            best = std::min(best, VesicleTest::pointTriangleDistance(p, x[corners[t]], x[corners[t + 1]], x[corners[t + 2]]));
        return best;
    };
    int allowed = 0, checked = 0;
    double beyondMargin = 0;
    for (int q = 0; q + 1 < (int) corners.size() / 3; q += 2) {
        // The quad's triangles (a, b, d) and (a, d, c): bond a-d, replaced by b-c.
        const int a = corners[3 * q], b = corners[3 * q + 1], d = corners[3 * q + 2], c = corners[3 * q + 5];
        if (veto.forbids({a, d, b, c}, x[a], x[d], x[b], x[c]))
            continue;
        allowed++;
        const int flipped[6] = {a, b, c, b, d, c};
        std::copy(flipped, flipped + 6, corners.begin() + 3 * q);
        coupling.setCorners(corners);
        std::vector<int> near;
        std::vector<double> clearances;
        coupling.nearClearances(near, clearances);
        const VesiclePlugin::mpcd::ParticleArrays p = solvent.particles();
        for (size_t k = 0; k < near.size(); k++) {
            const Vec3 r(p.x[near[k]], p.y[near[k]], p.z[near[k]]);
            const double exact = distance(r);
            ASSERT_LE(clearances[k], exact + 1e-9) << "flip " << allowed << ", particle at distance " << exact;
            checked++;
            beyondMargin = std::max(beyondMargin, exact);
        }
    }
    EXPECT_GT(allowed, 10);
    EXPECT_GT(checked, 10000);
    EXPECT_GT(beyondMargin, 0.6); // near particles farther than the margin were there to check
}

// How far a bond flip moves the surface: every point of the new triangles (k, i, l), (l, j, k) lies within
// MembraneCoupling::flipDisplacementBound of the old ones (i, j, k), (j, i, l). Random quads with membrane-like
// edges (0.67-1.33 nm), many of them skewed, are sampled on a grid of barycentric points. The distance between the
// lines ij and kl (the tetrahedron's height) is not such a bound for skewed quads: the test counts the quads
// where it falls short, so that a bound no larger than the height would fail here.
TEST(MembraneCoupling, AFlipMovesTheSurfaceNoFartherThanItsBound) {
    std::mt19937 random(23);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    auto oldDistance = [](const Vec3& p, const Vec3& i, const Vec3& j, const Vec3& k, const Vec3& l) {
        return std::min(VesicleTest::pointTriangleDistance(p, i, j, k), VesicleTest::pointTriangleDistance(p, j, i, l));
    };
    int quads = 0, heightShort = 0;
    while (quads < 2000) {
        // i, j on the x axis; k on one side, l on the other, each at a random height above the plane.
        const double bond = 0.67 + 0.66 * uniform(random);
        const Vec3 i(0, 0, 0), j(bond, 0, 0);
        const double phi = 1.6 * (uniform(random) - 0.5);
        const Vec3 k(bond * (1.6 * uniform(random) - 0.3), 0.5 + 0.8 * uniform(random), 0.6 * (uniform(random) - 0.5));
        const Vec3 l(bond * (1.6 * uniform(random) - 0.3), -(0.5 + 0.8 * uniform(random)) * std::cos(phi),
                     -(0.5 + 0.8 * uniform(random)) * std::sin(phi));
        bool fits = true;
        for (const Vec3& e : {k - i, k - j, l - i, l - j, k - l}) {
            const double length = std::sqrt(e.dot(e));
            fits = fits && length > 0.67 && length < 1.33;
        }
        if (!fits)
            continue;
        quads++;
        const double bound = VesiclePlugin::MembraneCoupling::flipDisplacementBound(i, j, k, l);
        const Vec3 normal = (j - i).cross(l - k);
        const double height = std::abs((k - i).dot(normal)) / std::sqrt(normal.dot(normal));
        ASSERT_GE(bound, height - 1e-12);
        double largest = 0;
        const int n = 24;
        for (int a = 0; a <= n; a++)
            for (int b = 0; a + b <= n; b++) {
                const double wa = a / (double) n, wb = b / (double) n, wc = 1 - wa - wb;
                for (const Vec3& p : {i * wa + k * wb + l * wc, j * wa + l * wb + k * wc})
                    largest = std::max(largest, oldDistance(p, i, j, k, l));
            }
        ASSERT_LE(largest, bound + 1e-12) << "quad " << quads << ": bond " << bond << ", k " << k << ", l " << l;
        if (largest > height + 1e-3)
            heightShort++;
    }
    EXPECT_GT(heightShort, 5);
    // A rhombus folded along ij: the lines' nearest points lie on both segments, and the bound is the height.
    const Vec3 i(0, 0, 0), j(1, 0, 0), k(0.5, 0.8, 0.1), l(0.5, -0.8, 0.1);
    EXPECT_NEAR(VesiclePlugin::MembraneCoupling::flipDisplacementBound(i, j, k, l), 0.1, 1e-12);
}

// Flips that follow each other on shared triangles move the surface by up to the sum of their displacements, not
// the largest. A pit: a vertex 1 nm below a ring of 8 vertices of radius 1.1 nm; its bonds to the ring are flipped
// one after another (each flip's old triangles include one the flip before made), and the triangles come to span
// the pit. After each flip every point of every triangle must lie within the coupling's flip displacement of the
// pit as it was; after the third the surface has moved farther than any single flip's bound, so that keeping the
// largest alone would fail here. The solvent (0.02 per cell) leaves the tetrahedra empty.
TEST(MembraneCoupling, FlipsOneAfterAnotherAddTheirDisplacements) {
    const int ring = 8;
    const double radius = 1.1, depth = 1.0;
    std::vector<Vec3> x = {Vec3(7, 7, 7 - depth)};
    for (int a = 0; a < ring; a++)
        x.push_back(Vec3(7 + radius * std::cos(2 * M_PI * a / ring), 7 + radius * std::sin(2 * M_PI * a / ring), 7));
    std::vector<int> corners;
    for (int a = 0; a < ring; a++)
        corners.insert(corners.end(), {0, 1 + a, 1 + (a + 1) % ring});
    const std::vector<int> original = corners;
    FlipVetoInSolvent pit(1.3, 0.1, 0.005, 0.02, 4, corners, x);
    VesiclePlugin::MembraneCoupling& coupling = pit.coupling;
    VesiclePlugin::FlipVeto& veto = pit.veto;
    auto moved = [&]() {
        double largest = 0;
        const int m = 12;
        for (size_t t = 0; t < corners.size(); t += 3)
            for (int a = 0; a <= m; a++)
                for (int b = 0; a + b <= m; b++) {
                    const double wa = a / (double) m, wb = b / (double) m;
                    const Vec3 p = x[corners[t]] * wa + x[corners[t + 1]] * wb + x[corners[t + 2]] * (1 - wa - wb);
                    double nearest = INFINITY;
                    for (size_t o = 0; o < original.size(); o += 3)
                        nearest = std::min(nearest, VesicleTest::pointTriangleDistance(p, x[original[o]], x[original[o + 1]],
                                                                                     x[original[o + 2]]));
                    largest = std::max(largest, nearest);
                }
        return largest;
    };
    double largestSingle = 0;
    for (int flip = 0; flip < 3; flip++) {
        // The bond (0, j) of the first triangle (0, j, k) still at the pit's bottom, and (j, 0, l) beside it.
        int t1 = -1, t2 = -1;
        for (int t = 0; t < (int) corners.size() / 3 && t1 < 0; t++)
            if (corners[3 * t] == 0)
                t1 = t;
        ASSERT_GE(t1, 0);
        const int j = corners[3 * t1 + 1], k = corners[3 * t1 + 2];
        int l = -1;
        for (int t = 0; t < (int) corners.size() / 3; t++)
            for (int q = 0; q < 3; q++)
                if (corners[3 * t + q] == j && corners[3 * t + (q + 1) % 3] == 0) {
                    t2 = t;
                    l = corners[3 * t + (q + 2) % 3];
                }
        ASSERT_GE(t2, 0);
        ASSERT_FALSE(veto.forbids({0, j, k, l}, x[0], x[j], x[k], x[l])) << "flip " << flip;
        largestSingle = std::max(largestSingle, VesiclePlugin::MembraneCoupling::flipDisplacementBound(x[0], x[j], x[k], x[l]));
        // (0, j, k), (j, 0, l) -> (k, 0, l), (l, j, k), the first at the end so that the next flip takes another.
        corners.erase(corners.begin() + 3 * std::max(t1, t2), corners.begin() + 3 * std::max(t1, t2) + 3);
        corners.erase(corners.begin() + 3 * std::min(t1, t2), corners.begin() + 3 * std::min(t1, t2) + 3);
        corners.insert(corners.end(), {l, j, k, 0, l, k});
        coupling.setCorners(corners);
        ASSERT_LE(moved(), coupling.flipDisplacement() + 1e-12) << "after flip " << flip;
    }
    EXPECT_GT(moved(), largestSingle + 0.05);
}

// A particle whose path in an interval is longer than the membrane's distance from its own periodic image may
// reach the membrane through another image than the one the triangle searches look at. A patch tilted along x
// (z from 3.25 at x = 1 to 6.75 at x = 8) in a 10 nm box: its periodic image is 3 nm away along x (uniqueReach
// 1.5 nm). A particle at x = 9.4 moving +x at 3 nm/ps, at the height of the patch's x = 1 edge, is 3.5 nm from
// the patch where the searches look and 1.6 nm from it through the boundary; with h = 0.5 ps its path in the
// interval (1.5 nm) plus the margin covers that: it must be near. With one MD step per collision its path in a
// step could reach the other image, which the bounce test does not look at: the step raises an OpenMMException
// naming that, rather than let it through; with 20 steps per collision it streams.
TEST(MembraneCoupling, APathLongerThanTheGapToTheMembranesImageIsNotMissed) {
    const int n = 8;
    std::vector<Vec3> x;
    for (int j = 0; j < n; j++)
        for (int i = 0; i < n; i++)
            x.push_back(Vec3(1.0 + i, 2.0 + j * 6.0 / (n - 1), 3.25 + 0.5 * i));
    std::vector<int> corners;
    for (int j = 0; j + 1 < n; j++)
        for (int i = 0; i + 1 < n; i++) {
            const int a = n * j + i, b = a + 1, c = a + n, d = c + 1;
            corners.insert(corners.end(), {a, b, d, a, d, c});
        }
    const std::vector<double> r0 = {9.4, 5.0, 3.3}, v0 = {3.0, 0.0, 0.0};
    std::vector<Vec3> velocities(x.size());
    const std::vector<double> masses(x.size(), 1.0);
    for (int steps : {20, 1}) {
        MPCDIntegrator integrator(1.0, 0.5, 130 * M_PI / 180, 0.5 / steps);
        VesiclePlugin::MPCDSolvent solvent;
        solvent.initialize(VesiclePlugin::MPCDSettings::fromIntegrator(integrator), Vec3(10, 10, 10), r0, v0);
        VesiclePlugin::MembraneCoupling coupling;
        coupling.flipVeto(solvent);
        VesiclePlugin::Executor serial;
        coupling.beginInterval(solvent, corners, x, false, serial);
        std::vector<int> near;
        std::vector<double> clearances;
        coupling.nearClearances(near, clearances);
        ASSERT_EQ(near.size(), 1u) << "the particle is near (" << steps << " steps per collision)";
        EXPECT_LE(clearances[0], 0.5);
        if (steps == 20)
            EXPECT_NO_THROW(coupling.streamStep(solvent, x, x, 0.5 / steps, 0.5 / steps, velocities, masses, serial));
        else
            EXPECT_THROW(
                {
                    try {
                        coupling.streamStep(solvent, x, x, 0.5, 0.5, velocities, masses, serial);
                    } catch (const OpenMM::OpenMMException& e) {
                        EXPECT_NE(std::string(e.what()).find("periodic image"), std::string::npos) << e.what();
                        throw;
                    }
                },
                OpenMM::OpenMMException);
    }
}

// One contact, by hand: a solvent particle (m = 2.5) meets a triangle at barycentric weights (0.2, 0.3, 0.5) of
// vertices with masses 1.3, 4.0, 7.0 and their own velocities. The effective mass of the contact point is
// M = 1 / sum w_k^2 / m_k, J = -2 mu (u - sum w_k v_k) with mu = m M / (m + M); each vertex's velocity changes by
// exactly -w_k J / m_k (an equal split of J would be off by 40-170 %), the relative velocity of particle and
// contact point is reversed, and momentum, kinetic energy and angular momentum (the particle at the contact point
// sum w_k r_k) are unchanged to round-off. A massless vertex (a fixed particle) takes nothing.
TEST(MembraneCoupling, OneContactExchangesTheImpulseByTheBarycentricWeights) {
    const double m = 2.5;
    const std::vector<double> masses = {1.3, 4.0, 7.0, 0.0};
    const std::vector<Vec3> r = {Vec3(1.0, 0.2, -0.4), Vec3(2.1, 1.3, 0.1), Vec3(0.7, 2.2, 0.5), Vec3(0, 0, 0)};
    std::vector<Vec3> v = {Vec3(0.3, -0.2, 0.5), Vec3(-0.4, 0.1, 0.2), Vec3(0.6, 0.4, -0.3), Vec3(0.1, 0.1, 0.1)};
    const double w[3] = {0.2, 0.3, 0.5};
    VesiclePlugin::MembraneBounce::Contact contact{{0, 1, 2}, {w[0], w[1], w[2]}};
    const Vec3 point = r[0] * w[0] + r[1] * w[1] + r[2] * w[2];
    Vec3 u(-1.7, 0.9, 2.3);
    const std::vector<Vec3> v0 = v;
    const Vec3 u0 = u;
    auto momentum = [&](const Vec3& uu, const std::vector<Vec3>& vv) {
        Vec3 p = uu * m;
        for (int k = 0; k < 3; k++) p += vv[k] * masses[k];
        return p;
    };
    auto energy = [&](const Vec3& uu, const std::vector<Vec3>& vv) {
        double e = 0.5 * m * uu.dot(uu);
        for (int k = 0; k < 3; k++) e += 0.5 * masses[k] * vv[k].dot(vv[k]);
        return e;
    };
    auto angular = [&](const Vec3& uu, const std::vector<Vec3>& vv) {
        Vec3 l = point.cross(uu) * m;
        for (int k = 0; k < 3; k++) l += r[k].cross(vv[k]) * masses[k];
        return l;
    };
    const Vec3 p0 = momentum(u, v), l0 = angular(u, v);
    const double e0 = energy(u, v);
    double inverseM = 0;
    for (int k = 0; k < 3; k++) inverseM += w[k] * w[k] / masses[k];
    const double mu = m / (m * inverseM + 1);
    const Vec3 wall0 = v0[0] * w[0] + v0[1] * w[1] + v0[2] * w[2];
    const Vec3 expectedJ = (u0 - wall0) * (-2 * mu);
    const Vec3 J = VesiclePlugin::MembraneCoupling::exchange(u, m, contact, v, masses);
    for (int d = 0; d < 3; d++) {
        ASSERT_NEAR(J[d], expectedJ[d], 1e-14);
        ASSERT_NEAR(u[d], u0[d] + expectedJ[d] / m, 1e-14);
        for (int k = 0; k < 3; k++)
            ASSERT_NEAR(v[k][d], v0[k][d] - w[k] * expectedJ[d] / masses[k], 1e-14) << "vertex " << k;
        ASSERT_EQ(v[3][d], v0[3][d]);
    }
    const Vec3 wall = v[0] * w[0] + v[1] * w[1] + v[2] * w[2];
    for (int d = 0; d < 3; d++) {
        ASSERT_NEAR(u[d] - wall[d], -(u0[d] - wall0[d]), 1e-13);
        ASSERT_NEAR(momentum(u, v)[d], p0[d], 1e-13);
        ASSERT_NEAR(angular(u, v)[d], l0[d], 1e-13);
    }
    ASSERT_NEAR(energy(u, v), e0, 1e-13 * e0);
}

// A particle squeezed between two patches closing in on it (0.002 nm apart, each moving 0.1 nm/ps towards the
// other over a step of 0.005 ps) meets them more often in one step than bounce() follows contacts: wherever the
// search gives up, the particle must end the step between the patches, on the side of each it came from, and
// the step must count as done (t = h), whatever its speed.
TEST(MembraneBounce, ASqueezedParticleEndsTheStepBetweenTheSurfaces) {
    const double h = 0.005, gap = 0.002, w = 0.1, z0 = 5.0;
    std::vector<Vec3> start, end;
    for (double z : {z0, z0 + gap})
        for (double y : {0.0, 4.0})
            for (double x : {0.0, 4.0})
                start.push_back(Vec3(x, y, z));
    for (size_t k = 0; k < start.size(); k++)
        end.push_back(start[k] + Vec3(0, 0, (k < 4 ? w : -w) * h));
    const std::vector<int> corners = {0, 1, 3, 0, 3, 2, 4, 5, 7, 4, 7, 6};
    VesiclePlugin::MembraneBounce surface;
    surface.setSurface(corners, start, end, h, Vec3(20, 20, 20), 0.5, false, 1);
    VesiclePlugin::MembraneBounce::Scratch scratch;
    const double lowEnd = z0 + w * h, highEnd = z0 + gap - w * h;
    int squeezed = 0;
    for (double speed : {2.0, 10.0, 50.0, 200.0}) {
        double p[3] = {2.0, 1.7, z0 + 0.5 * gap}, v[3] = {0.5, -0.3, speed}, t = 0;
        std::vector<VesiclePlugin::MembraneBounce::Contact> contacts;
        const int n = surface.bounce(p, v, t, scratch, contacts);
        ASSERT_EQ(n, (int) contacts.size());
        ASSERT_GT(n, 0) << "speed " << speed;
        // The caller streams the rest of the step on a straight line.
        const double z = p[2] + v[2] * (h - t);
        ASSERT_GT(z, lowEnd) << "speed " << speed << ", " << n << " contacts, t = " << t;
        ASSERT_LT(z, highEnd) << "speed " << speed << ", " << n << " contacts, t = " << t;
        ASSERT_GE(t, 0.0);
        ASSERT_LE(t, h);
        if (n >= 64) {
            squeezed++;
            ASSERT_EQ(t, h) << "speed " << speed;
        }
    }
    // The fastest particles meet the patches more often than the search follows.
    ASSERT_GT(squeezed, 0);
}
