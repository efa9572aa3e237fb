#ifndef VESICLE_REFERENCE_KERNELS_H_
#define VESICLE_REFERENCE_KERNELS_H_

#include "VesicleKernels.h"
#include "internal/MPCDSolvent.h"
#include "internal/MembraneCalculator.h"
#include "internal/MembraneForceImpl.h"
#include "openmm/OpenMMException.h"
#include <algorithm>
#include <istream>
#include <ostream>
#include "openmm/internal/ContextImpl.h"
#include "ReferencePlatform.h"

namespace VesiclePlugin {

/** The positions, forces and other data of a Reference-derived platform (Reference and CPU). */
inline OpenMM::ReferencePlatform::PlatformData& referenceData(OpenMM::ContextImpl& context) {
    return *reinterpret_cast<OpenMM::ReferencePlatform::PlatformData*>(context.getPlatformData());
}

/**
 * MembraneForce on the Reference platform: the plain, serial evaluation of the MembraneCalculator stages.
 * The CPU kernel derives from it and only replaces the executor that runs the stages.
 */
class ReferenceCalcMembraneForceKernel : public CalcMembraneForceKernel {
public:
    ReferenceCalcMembraneForceKernel(std::string name, const OpenMM::Platform& platform)
        : CalcMembraneForceKernel(name, platform) {}
    void initialize(const OpenMM::System& system, const MembraneForce& force) override {
        calculator.initialize(force, system.getNumParticles());
        int seed = force.getBondFlipSeed();
        if (seed == 0)
            seed = (int) (std::random_device()() & 0x7fffffff) | 1;
        flipRandom.seed((uint64_t) seed);
        readFlipParameters(force);
    }
    double execute(OpenMM::ContextImpl& context, bool includeForces, bool includeEnergy) override {
        auto& data = referenceData(context);
        return calculator.compute(*data.positions, includeForces ? data.forces : nullptr, executor(context));
    }
    void copyParametersToContext(OpenMM::ContextImpl& context, const MembraneForce& force) override {
        calculator.setParameters(MembraneModelParameters::fromForce(force));
        readFlipParameters(force);
    }
    int flipBonds(OpenMM::ContextImpl& context, int attempts) override {
        if (!(flipKT > 0))
            throw OpenMM::OpenMMException("MembraneForce: set the bond flip kT with setBondFlips() first");
        const int accepted = calculator.flipBonds(*referenceData(context).positions, attempts, flipKT, flipRandom, flipVeto);
        flipsAttempted += attempts;
        flipsAccepted += accepted;
        return accepted;
    }
    void getFlipStatistics(long long& attempted, long long& accepted) const override {
        attempted = flipsAttempted;
        accepted = flipsAccepted;
    }
    void setFlipVeto(FlipVeto* veto) override { flipVeto = veto; }
    void writeState(std::ostream& stream) const override {
        const std::vector<int> triangles = getTriangles();
        const int64_t n = (int64_t) triangles.size();
        stream.write(reinterpret_cast<const char*>(&n), sizeof(n));
        stream.write(reinterpret_cast<const char*>(triangles.data()), n * sizeof(int));
        stream.write(reinterpret_cast<const char*>(&flipsAttempted), sizeof(flipsAttempted));
        stream.write(reinterpret_cast<const char*>(&flipsAccepted), sizeof(flipsAccepted));
        stream << flipRandom << ' ';
    }
    void readState(std::istream& stream) override {
        int64_t n;
        stream.read(reinterpret_cast<char*>(&n), sizeof(n));
        if (!stream || n != 3 * (int64_t) calculator.getMesh().numTriangles())
            throw OpenMM::OpenMMException("MembraneForce: the checkpoint does not match this force's triangles");
        std::vector<int> triangles(n);
        stream.read(reinterpret_cast<char*>(triangles.data()), n * sizeof(int));
        stream.read(reinterpret_cast<char*>(&flipsAttempted), sizeof(flipsAttempted));
        stream.read(reinterpret_cast<char*>(&flipsAccepted), sizeof(flipsAccepted));
        stream >> flipRandom;
        stream.get();
        if (!stream)
            throw OpenMM::OpenMMException("MembraneForce: the checkpoint is truncated");
        setTriangles(triangles);
    }
    std::vector<MembraneMeasurements> getMeasurements(OpenMM::ContextImpl& context) override {
        return calculator.measure(*referenceData(context).positions);
    }
    std::vector<int> getTriangles() const override {
        return calculator.getMesh().getTriangles();
    }
    void setTriangles(const std::vector<int>& triangles) override {
        MembraneMesh mesh = calculator.getMesh();
        mesh.setTriangles(triangles);
        calculator.setMesh(mesh);
    }

protected:
    /** How the stages run: inline, one thread. */
    virtual Executor& executor(OpenMM::ContextImpl& context) {
        return serial;
    }
    MembraneCalculator calculator;

private:
    void readFlipParameters(const MembraneForce& force) {
        double attemptsPerBond;
        int interval;
        force.getBondFlips(flipKT, attemptsPerBond, interval);
    }
    Executor serial;
    std::mt19937_64 flipRandom;
    double flipKT = 0;
    long long flipsAttempted = 0, flipsAccepted = 0;
    FlipVeto* flipVeto = nullptr;
};

/**
 * MPCDIntegrator on the Reference platform: velocity Verlet for the System's particles and the MPCDSolvent's
 * streaming and collisions, run serially. The CPU kernel derives from it and only replaces the executor.
 */
class ReferenceIntegrateMPCDStepKernel : public IntegrateMPCDStepKernel {
public:
    ReferenceIntegrateMPCDStepKernel(std::string name, const OpenMM::Platform& platform, OpenMM::ContextImpl& context)
        : IntegrateMPCDStepKernel(name, platform), contextImpl(&context) {}
    void initialize(const OpenMM::System& system, const MPCDIntegrator& integrator, const std::vector<double>& positions,
                    const std::vector<double>& velocities) override {
        if (system.getNumConstraints() > 0)
            throw OpenMM::OpenMMException("MPCDIntegrator: constraints are not supported");
        masses.resize(system.getNumParticles());
        for (int i = 0; i < system.getNumParticles(); i++) {
            if (system.isVirtualSite(i))
                throw OpenMM::OpenMMException("MPCDIntegrator: virtual sites are not supported");
            masses[i] = system.getParticleMass(i);
        }
        OpenMM::Vec3 a, b, c;
        system.getDefaultPeriodicBoxVectors(a, b, c);
        box = checkedBox(a, b, c);
        solvent.initialize(MPCDSettings::fromIntegrator(integrator), box, positions, velocities);
        frictionRandom.seed((uint64_t) (uint32_t) integrator.getRandomNumberSeed() * 0x9E3779B97F4A7C15ULL + 1);
        stepsPerCollision = integrator.getStepsPerCollision();
        stepsSinceCollision = 0;
    }
    void execute(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator, bool& forcesValid) override {
        auto& data = referenceData(context);
        if (checkedBox(data.periodicBoxVectors[0], data.periodicBoxVectors[1], data.periodicBoxVectors[2]) != box)
            throw OpenMM::OpenMMException("MPCDIntegrator: the periodic box cannot change during a run");
        const int groups = integrator.getIntegrationForceGroups();
        std::vector<OpenMM::Vec3>& x = *data.positions;
        std::vector<OpenMM::Vec3>& v = *data.velocities;
        const double dt = integrator.getStepSize();
        energyTolerance = integrator.getStepEnergyTolerance() > 0 ? integrator.getStepEnergyTolerance() : integrator.getKT();
        if (!corners.empty())
            gatherCorners(context); // bond flips may have changed the triangles since the interval began
        if (!forcesValid)
            potentialEnergy = context.calcForcesAndEnergy(true, true, groups);
        double elapsed = stepsSinceCollision * dt;
        advance(context, integrator, groups, dt, 0, elapsed);
        forcesValid = true;
        if (integrator.getFriction() > 0) {
            // Langevin friction and noise on the System's particles (the O part of a BAOAB-like splitting).
            const double c = std::exp(-integrator.getFriction() * dt);
            std::normal_distribution<double> gauss(0.0, 1.0);
            for (size_t i = 0; i < masses.size(); i++)
                if (masses[i] > 0) {
                    const double s = std::sqrt(integrator.getKT() / masses[i] * (1 - c * c));
                    v[i] = v[i] * c + OpenMM::Vec3(gauss(frictionRandom), gauss(frictionRandom), gauss(frictionRandom)) * s;
                }
        }
        data.time += dt;
        data.stepCount++;
        if (++stepsSinceCollision == stepsPerCollision) {
            solvent.streamAndCollide(x, v, masses, executor(context));
            stepsSinceCollision = 0;
            // The solvent near the membranes for the next interval, chosen now so that flips at the start of
            // the next step already see it.
            selectNearMembranes(context, integrator);
        }
    }
    /** MPCDIntegrator::step calls it before every execute(): the settings and the near solvent are current. */
    void prepareStep(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator) override {
        solvent.updateSettings(MPCDSettings::fromIntegrator(integrator));
        if (!vetoInstalled) {
            // Flips must not carry solvent across the membrane: the solvent vetoes them.
            for (OpenMM::ForceImpl* impl : context.getForceImpls())
                if (MembraneForceImpl* membrane = dynamic_cast<MembraneForceImpl*>(impl))
                    membrane->setFlipVeto(&solvent.flipVeto());
            vetoInstalled = true;
        }
        if (!nearSelected)
            selectNearMembranes(context, integrator);
    }
    double computeKineticEnergy(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator) override {
        const std::vector<OpenMM::Vec3>& v = *referenceData(context).velocities;
        double energy = 0;
        for (size_t i = 0; i < masses.size(); i++)
            energy += 0.5 * masses[i] * v[i].dot(v[i]);
        return energy;
    }
    int getNumSolventParticles() const override { return solvent.numParticles(); }
    std::vector<double> getSolventPositions() const override { return solvent.getPositions(); }
    std::vector<double> getSolventVelocities() const override { return solvent.getVelocities(); }
    void setSolventPositions(const std::vector<double>& positions) override {
        solvent.setPositions(positions);
        nearSelected = false; // choose the particles near the membranes again
    }
    void setSolventVelocities(const std::vector<double>& velocities) override { solvent.setVelocities(velocities); }
    double getSolventKineticEnergy() const override { return solvent.kineticEnergy(); }
    long long getNumCollisions() const override { return solvent.numCollisions(); }
    long long getNumMembraneBounces() const override { return solvent.numMembraneBounces(); }
    double getShearOffset() const override { return solvent.shearOffset(); }
    long long getShearStress(double& kinetic, double& collisional) const override {
        return solvent.shearStress(kinetic, collisional);
    }
    void resetShearStress() override { solvent.resetShearStress(); }
    void createCheckpoint(std::ostream& stream) const override {
        stream.write(reinterpret_cast<const char*>(&stepsSinceCollision), sizeof(stepsSinceCollision));
        stream.write(reinterpret_cast<const char*>(&subdividedSteps), sizeof(subdividedSteps));
        const int64_t n = (int64_t) corners.size();
        stream.write(reinterpret_cast<const char*>(&n), sizeof(n));
        stream.write(reinterpret_cast<const char*>(corners.data()), n * sizeof(int));
        const int64_t numReference = (int64_t) nearReference.size();
        stream.write(reinterpret_cast<const char*>(&numReference), sizeof(numReference));
        stream.write(reinterpret_cast<const char*>(nearReference.data()), numReference * sizeof(OpenMM::Vec3));
        stream.write(reinterpret_cast<const char*>(&nearDisplacement), sizeof(nearDisplacement));
        solvent.writeCheckpoint(stream);
        MembraneForceImpl::writeAll(*contextImpl, stream); // triangulations changed by bond flips
        stream << frictionRandom << ' ';
    }
    void loadCheckpoint(std::istream& stream) override {
        stream.read(reinterpret_cast<char*>(&stepsSinceCollision), sizeof(stepsSinceCollision));
        stream.read(reinterpret_cast<char*>(&subdividedSteps), sizeof(subdividedSteps));
        int64_t n = 0;
        stream.read(reinterpret_cast<char*>(&n), sizeof(n));
        if (!stream || n < 0 || n > (int64_t(1) << 31))
            throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt");
        corners.resize(n);
        stream.read(reinterpret_cast<char*>(corners.data()), n * sizeof(int));
        findMembraneVertices();
        int64_t numReference = 0;
        stream.read(reinterpret_cast<char*>(&numReference), sizeof(numReference));
        if (!stream || (numReference != 0 && numReference != (int64_t) masses.size()))
            throw OpenMM::OpenMMException("MPCDIntegrator: the checkpoint is corrupt");
        nearReference.resize(numReference);
        stream.read(reinterpret_cast<char*>(nearReference.data()), numReference * sizeof(OpenMM::Vec3));
        stream.read(reinterpret_cast<char*>(&nearDisplacement), sizeof(nearDisplacement));
        solvent.readCheckpoint(stream);
        MembraneForceImpl::readAll(*contextImpl, stream);
        stream >> frictionRandom;
        stream.get();
        nearSelected = true; // the checkpoint holds the near particles of the interval
    }

protected:
    /** How streaming and collisions run: inline, one thread. */
    virtual Executor& executor(OpenMM::ContextImpl& context) { return serial; }

private:
    /** Gather every MembraneForce's triangles and choose the solvent particles that may reach them. */
    void selectNearMembranes(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator) {
        const std::vector<OpenMM::Vec3>& x = *referenceData(context).positions;
        gatherCorners(context);
        if (!corners.empty()) {
            bounce.setSurface(corners, x, x, integrator.getCollisionTime(), box, 0.5 * integrator.getCellSize(),
                              sheared(integrator));
            solvent.selectNearMembrane(bounce, NEAR_MEMBRANE_MARGIN);
        }
        nearReference = x;
        nearDisplacement = 0;
        findMembraneVertices();
        nearSelected = true;
    }
    /**
     * Whether a membrane vertex has moved (from savedX to x) farther from where it was when the near particles
     * were chosen than the margin allows; if so, bring the solvent to the step's start and add the particles
     * the membrane may now reach. Every particle that can meet the membrane in this step is then among them.
     */
    void keepNearParticlesComplete(const MPCDIntegrator& integrator, double elapsed) {
        const std::vector<OpenMM::Vec3>& x = *referenceData(*contextImpl).positions;
        double largest = 0;
        for (int i : membraneVertices) {
            const OpenMM::Vec3 d = x[i] - nearReference[i];
            largest = std::max(largest, d.dot(d));
        }
        // Over the step the vertices move on straight lines, so no farther than at its start or its end.
        nearDisplacement = std::max(nearDisplacement, std::sqrt(largest));
        if (nearDisplacement + solvent.flipHeight() < NEAR_MEMBRANE_MARGIN)
            return;
        bounce.setSurface(corners, savedX, savedX, integrator.getCollisionTime() - elapsed, box,
                          0.5 * integrator.getCellSize(), sheared(integrator));
        solvent.addNearMembrane(bounce, NEAR_MEMBRANE_MARGIN, elapsed);
        nearReference = savedX;
        largest = 0;
        for (int i : membraneVertices) {
            const OpenMM::Vec3 d = x[i] - savedX[i];
            largest = std::max(largest, d.dot(d));
        }
        nearDisplacement = std::sqrt(largest);
    }
    /** The membranes' vertices, from the triangles (bond flips change the triangles, never this set). */
    void findMembraneVertices() {
        membraneVertices.assign(corners.begin(), corners.end());
        std::sort(membraneVertices.begin(), membraneVertices.end());
        membraneVertices.erase(std::unique(membraneVertices.begin(), membraneVertices.end()), membraneVertices.end());
    }
    /** Whether the z boundary is a Lees–Edwards one (shear now, or an offset left by earlier shear). */
    bool sheared(const MPCDIntegrator& integrator) const {
        return integrator.getShearRate() != 0 || solvent.shearOffset() != 0;
    }
    /** The current triangles of every MembraneForce of the Context, one after another. */
    void gatherCorners(OpenMM::ContextImpl& context) {
        corners.clear();
        for (OpenMM::ForceImpl* impl : context.getForceImpls())
            if (MembraneForceImpl* membrane = dynamic_cast<MembraneForceImpl*>(impl)) {
                const std::vector<int> t = membrane->getTriangles();
                corners.insert(corners.end(), t.begin(), t.end());
            }
    }
    bool nearSelected = false, vetoInstalled = false;
    std::mt19937_64 frictionRandom;
    /**
     * Velocity Verlet over dt: half kick, drift, new forces, half kick. The membrane's tether walls at l_min and
     * l_max are steep only within a few 1e-3 nm: a drift can jump across one (the force then reports an infinite
     * energy) or deep into one (the energy is no longer conserved). Such a step is undone and done again as two
     * steps of dt/2, recursively, until the step changes the energy (kinetic + potential of the integrated
     * forces) by less than kT: a time step that would cross the limits is never taken (physics.md section 1).
     */
    void advance(OpenMM::ContextImpl& context, const MPCDIntegrator& integrator, int groups, double dt, int depth,
                 double& elapsed) {
        auto& data = referenceData(context);
        std::vector<OpenMM::Vec3>& x = *data.positions;
        std::vector<OpenMM::Vec3>& v = *data.velocities;
        std::vector<OpenMM::Vec3>& f = *data.forces;
        savedX = x;
        savedV = v;
        savedF = f;
        double energyBefore = potentialEnergy + kineticEnergy(v);
        for (size_t i = 0; i < masses.size(); i++)
            if (masses[i] > 0) {
                v[i] += f[i] * (0.5 * dt / masses[i]);
                x[i] += v[i] * dt;
            }
        // The walls of a capillary or slit hold the System's particles too (bounce-back, as the solvent).
        solvent.confine(x, v, masses, savedX, dt);
        bool crossed = false;
        double energy = 0;
        try {
            energy = context.calcForcesAndEnergy(true, true, groups);
        } catch (const OpenMM::OpenMMException& e) {
            if (std::string(e.what()).find("energy is infinite") == std::string::npos || depth >= MAX_STEP_HALVINGS)
                throw;
            crossed = true;
        }
        // The solvent near a membrane streams with this step and bounces from its triangles, which moved from
        // savedX to x at exactly the vertices' present (half-step) velocities, so the exchange of momentum and
        // energy with the vertices is exact: no integration error. The bounces change velocities only, not the
        // forces, so a step that crossed a tether wall is rejected before the solvent moves.
        const bool membranes = !corners.empty() && !crossed;
        if (membranes) {
            keepNearParticlesComplete(integrator, elapsed);
            if ((int) nearBackup.size() <= depth)
                nearBackup.resize(depth + 1);
            solvent.saveNear(nearBackup[depth]);
            bounce.setSurface(corners, savedX, x, dt, box, 0.5 * integrator.getCellSize(), sheared(integrator));
            const double kineticBefore = kineticEnergy(v);
            solvent.streamNearMembrane(bounce, dt, elapsed + dt, nearDisplacement, v, masses, executor(context));
            energyBefore += kineticEnergy(v) - kineticBefore;
        }
        if (!crossed) {
            for (size_t i = 0; i < masses.size(); i++)
                if (masses[i] > 0)
                    v[i] += f[i] * (0.5 * dt / masses[i]);
            const double change = energy + kineticEnergy(v) - energyBefore;
            if (std::abs(change) <= energyTolerance || depth >= MAX_STEP_HALVINGS) {
                potentialEnergy = energy;
                elapsed += dt;
                return;
            }
        }
        // Undo the step (System and nearby solvent) and do it in two halves.
        x = savedX;
        v = savedV;
        f = savedF;
        if (membranes)
            solvent.restoreNear(nearBackup[depth]);
        subdividedSteps++;
        advance(context, integrator, groups, 0.5 * dt, depth + 1, elapsed);
        advance(context, integrator, groups, 0.5 * dt, depth + 1, elapsed);
    }
    std::vector<std::vector<double>> nearBackup; // per recursion depth
    double kineticEnergy(const std::vector<OpenMM::Vec3>& v) const {
        double sum = 0;
        for (size_t i = 0; i < masses.size(); i++)
            sum += 0.5 * masses[i] * v[i].dot(v[i]);
        return sum;
    }
    double potentialEnergy = 0, energyTolerance = 1.0;
    static constexpr int MAX_STEP_HALVINGS = 20;
    std::vector<OpenMM::Vec3> savedX, savedV, savedF;

public:
    /** How many steps had to be halved to keep the membrane within its tether limits. */
    long long getNumSubdividedSteps() const override { return subdividedSteps; }

private:
    long long subdividedSteps = 0;
    OpenMM::ContextImpl* contextImpl;
    static OpenMM::Vec3 checkedBox(const OpenMM::Vec3& a, const OpenMM::Vec3& b, const OpenMM::Vec3& c) {
        if (a[1] != 0 || a[2] != 0 || b[0] != 0 || b[2] != 0 || c[0] != 0 || c[1] != 0)
            throw OpenMM::OpenMMException("MPCDIntegrator: the periodic box must be rectangular (orthorhombic)");
        return OpenMM::Vec3(a[0], b[1], c[2]);
    }
    MPCDSolvent solvent;
    MembraneBounce bounce;
    std::vector<int> corners;                // the triangles of every MembraneForce, System particle indices
    // The solvent particles near the membrane are those within their path length plus this margin (nm) of it
    // when they were chosen. No other particle can meet it while no point of the surface has moved farther than
    // the margin: the vertices' displacement plus the height of the bond flips' tetrahedra. Beyond that more
    // are chosen.
    static constexpr double NEAR_MEMBRANE_MARGIN = 0.5;
    std::vector<OpenMM::Vec3> nearReference; // the System's positions when the near particles were chosen
    double nearDisplacement = 0;
    std::vector<int> membraneVertices;       // the System particles that are membrane vertices             // the largest distance of a vertex from there since
    std::vector<double> masses;
    OpenMM::Vec3 box;
    int stepsPerCollision = 1, stepsSinceCollision = 0;
    Executor serial;
};

} // namespace VesiclePlugin

#endif
