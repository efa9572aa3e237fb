#ifndef VESICLE_MPCD_SOLVENT_H_
#define VESICLE_MPCD_SOLVENT_H_

#include "MPCDIntegrator.h"
#include "internal/Executor.h"
#include "internal/MembraneBounce.h"
#include "internal/MembraneCalculator.h"
#include "internal/mpcd/CellList.h"
#include "internal/mpcd/Geometry.h"
#include "internal/mpcd/LeesEdwards.h"
#include "internal/mpcd/Particles.h"
#include "internal/mpcd/SRDCollision.h"
#include "internal/mpcd/Streaming.h"
#include "internal/mpcd/WallImages.h"
#include "openmm/Vec3.h"
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <vector>

namespace VesiclePlugin {

/** The parameters of an MPCDIntegrator as the solvent uses them, checked. */
struct MPCDSettings {
    double kT, h, alpha, cellSize, density, mass;
    bool thermostat;
    double acceleration[3];
    double shearRate;
    MPCDIntegrator::Geometry geometry;
    double wallSize;
    MPCDIntegrator::WallScheme wallScheme;
    uint64_t seed;
    /** Read and check an integrator's parameters (OpenMMException naming what is wrong). */
    static MPCDSettings fromIntegrator(const MPCDIntegrator& integrator);
};

/**
 * The MPCD solvent of one Context and the collision step that couples it to the System's particles.
 *
 * It strings the pieces of internal/mpcd together in the order of physics.md section 3: stream for h
 * (walls, body force; mpcd/Streaming.h) and wrap (Lees–Edwards), draw the grid shift, bin solvent and
 * solutes (mpcd/CellList.h), collide (mpcd/SRDCollision.h). Streaming is split over particle ranges and the
 * collision over cell ranges among the executor's threads; all random numbers are functions of
 * (seed, collision index, cell), so the result does not depend on the number of threads.
 *
 * Solutes are the System's particles with mass > 0: their mass enters the cell means and their relative
 * velocities are rotated like the solvent's. Their positions are not changed (velocity Verlet moves them).
 */
class OPENMM_EXPORT MPCDSolvent {
public:
    /**
     * Create the solvent in an orthorhombic box: filled uniformly in the free volume with Maxwell–Boltzmann
     * velocities (plus the shear profile), or from the given positions and velocities (3 numbers each).
     */
    void initialize(const MPCDSettings& settings, const OpenMM::Vec3& box, const std::vector<double>& positions,
                    const std::vector<double>& velocities);
    /** Take the parameters that may change during a run: kT, alpha, thermostat, acceleration, shear rate. */
    void updateSettings(const MPCDSettings& settings);
    /**
     * One collision step: stream the solvent for h, then collide solvent and solutes.
     *
     * @param positions   the System's positions (nm), as in the Context (not wrapped)
     * @param velocities  the System's velocities (nm/ps), changed by the collision
     * @param masses      the System's masses (amu); particles of mass 0 do not take part
     */
    void streamAndCollide(const std::vector<OpenMM::Vec3>& positions, std::vector<OpenMM::Vec3>& velocities,
                          const std::vector<double>& masses, Executor& executor);
    /**
     * At the start of a collision interval: choose the solvent particles that may reach a membrane during it
     * (within |v| h + margin of its bounding box, the membrane given by membrane.setSurface). They stream with
     * the MD steps (streamNearMembrane), the others at the collision.
     */
    void selectNearMembrane(MembraneBounce& membrane, double margin);
    /**
     * During a collision interval, elapsed (ps) after its start, when the membrane has moved farther than the
     * margin since the particles were chosen: stream the others freely to the present and add those that may
     * now reach the membrane (as selectNearMembrane, for the rest of the interval).
     */
    void addNearMembrane(MembraneBounce& membrane, double margin, double elapsed);
    /**
     * Stream the chosen particles by dt, bouncing from the membrane (set for this MD step), up to time tEnd
     * since the last collision. Vertex velocities receive the momentum.
     */
    void streamNearMembrane(MembraneBounce& membrane, double dt, double tEnd, double displacement,
                            std::vector<OpenMM::Vec3>& velocities, const std::vector<double>& masses,
                            Executor& executor);
    /** The most a bond flip allowed since the particles were chosen moved the surface (nm). */
    double flipHeight() const { return veto.flipHeight; }
    /**
     * A veto for bond flips: a flip is forbidden when a solvent particle lies in the tetrahedron the surface
     * sweeps (it would change sides of the membrane). Every particle that can be there is one of those chosen
     * by selectNearMembrane(), whose positions are current during a collision interval.
     */
    FlipVeto& flipVeto() { return veto; }
    /**
     * Keep the System's particles inside the walls (capillary, slit): a particle whose drift from start (over
     * dt with velocity v) ends outside is bounced back (v -> -v) at the wall like the solvent, and streams on
     * for the rest of dt. x and v are changed in place. Returns the number of bounces.
     */
    long long confine(std::vector<OpenMM::Vec3>& x, std::vector<OpenMM::Vec3>& v, const std::vector<double>& masses,
                      const std::vector<OpenMM::Vec3>& start, double dt) const;
    /** Copy (restore) the state of the particles near a membrane, to undo a rejected MD step. */
    void saveNear(std::vector<double>& backup) const;
    void restoreNear(const std::vector<double>& backup);
    /** The number of bounces of solvent particles from membranes so far. */
    long long numMembraneBounces() const { return membraneBounces; }

    int numParticles() const { return solvent.size(); }
    std::vector<double> getPositions() const;
    std::vector<double> getVelocities() const;
    /** Positions must be finite and in the free volume; they are wrapped into the box. */
    void setPositions(const std::vector<double>& positions);
    void setVelocities(const std::vector<double>& velocities);
    double kineticEnergy() const;
    long long numCollisions() const { return (long long) collisions; }
    double shearOffset() const { return le.offset(box, time); }
    /**
     * The xz shear stress averaged over the collision steps since the last reset (kJ/mol/nm^3), measured in a
     * sheared periodic box: the x-momentum flux along z, kinetic part (1/(V h)) sum m v_z int v_x dt over each
     * streaming step (with the Lees–Edwards jump of v_x at a crossing) and collisional part
     * (1/(V h)) sum Delta p_x r_z (R. G. Winkler, C.-C. Huang, JCP 130, 074907 (2009)). The viscosity is
     * stress / shear rate. Returns the number of steps averaged (0 if none).
     */
    long long shearStress(double& kinetic, double& collisional) const;
    void resetShearStress();
    const mpcd::Box& getBox() const { return box; }
    void writeCheckpoint(std::ostream& stream) const;
    void readCheckpoint(std::istream& stream);

private:
    template <class G>
    void step(const G& geometry, const std::vector<OpenMM::Vec3>& positions, std::vector<OpenMM::Vec3>& velocities,
              const std::vector<double>& masses, Executor& executor);
    template <class G>
    void streamNear(const G& geometry, MembraneBounce& membrane, double dt, double tEnd, double displacement,
                    std::vector<OpenMM::Vec3>& velocities, const std::vector<double>& masses, Executor& executor);
    /** Per thread of streamNear: its triangle search state, the impulses for the vertices, its counts. */
    struct NearThread {
        MembraneBounce::Scratch scratch;
        std::vector<MembraneBounce::Impulse> impulses;
        long long bounces = 0, activated = 0;
    };
    std::vector<NearThread> nearThreads;
    // Below this many near particles streamNear runs on one thread: at ~11000 (a 500-vertex vesicle) two threads
    // made a shear run slower, 210 s per tau against 162 s on one (examples/vesicle_in_shear.py).
    static constexpr size_t MIN_NEAR_FOR_THREADS = 30000;
    /** Near particle n (waiting at bulkTime) joins the MD steps: it streams freely to elapsed. */
    void activate(size_t n, double elapsed);
    /** Every waiting near particle joins the MD steps, at nearTime. */
    void activateAll();
    /** The body force per mass, or nullptr if there is none. */
    const double* acceleration() const;
    bool isOutside(const double* r) const;
    /** fn(geometry) with the geometry of the settings (Cylinder, Slit or Bulk), returning what fn returns. */
    template <class F>
    decltype(auto) withGeometry(F&& fn) const {
        switch (settings.geometry) {
        case MPCDIntegrator::Capillary:
            return fn(cylinder);
        case MPCDIntegrator::Slit:
            return fn(slit);
        default:
            return fn(mpcd::Bulk());
        }
    }
    /** Forget the near particles: none streams with the MD steps, the others are at the interval's start. */
    void clearNear();
    /** Stream particle i freely (walls, body force, Lees–Edwards) by dt, ending at time tEnd. */
    void streamOne(mpcd::ParticleArrays& p, int i, double tEnd, double dt, const double* g);
    /** Three stored per-particle arrays as 3 numbers per particle in the user's order (see ids). */
    std::vector<double> inUserOrder(const std::vector<double>& a, const std::vector<double>& b,
                                    const std::vector<double>& c) const;
    MPCDSettings settings;
    mpcd::Box box;
    mpcd::LeesEdwards le;
    mpcd::SRDParameters srd;
    mpcd::Slit slit{mpcd::Box(), 0.25};          // replaced in initialize()
    mpcd::Cylinder cylinder{mpcd::Box(), 0.25};
    double time = 0;          // solvent time (ps): collisions * h
    uint64_t collisions = 0;  // collisions done
    mpcd::ParticleStorage solvent, solutes;
    std::vector<int> ids;         // the user's index of each stored solvent particle (storage is sorted by cell)
    std::vector<int> soluteIndex; // System particle of each solute
    std::vector<int> soluteWrap;  // how many Lz the solute's z was moved by to wrap it
    double kineticFlux(int begin, int end) const;
    std::vector<double> flux;                 // per-thread kinetic stress of the current step
    std::vector<int> near;        // particles streaming with the MD steps in this interval (near a membrane)
    long long nearGeneration = 0; // changes whenever the near particles move
    double bulkTime = 0;          // how far into the interval the other particles have streamed (ps)
    double nearTime = 0;          // how far the near particles that stream with the MD steps have (ps)
    // Per near particle: whether it streams with the MD steps (active) or still waits with the others at
    // bulkTime (lazy); for a lazy one, its clearance from the membrane then and a bound on its speed.
    std::vector<char> nearActive;
    std::vector<double> nearClearance, nearPathSpeed;
    long long numLazy = 0;
    double nearMargin = 0.5; // the margin (and the largest clearance) of the last selection (nm)
    struct Veto : FlipVeto {
        MPCDSolvent* solvent = nullptr;
        long long generation = -1;
        std::vector<int> cellStart, cellParticles;
        double flipHeight = 0; // the largest height of the tetrahedra of the flips allowed since the selection
        bool forbids(const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k, const OpenMM::Vec3& l) override;
        bool forbidden(const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k, const OpenMM::Vec3& l);
        /** Bin the near particles into the collision cells (n per axis) if they moved since the last time. */
        void bin();
        /** After an allowed flip: the waiting particles' clearances become at most their distance from it. */
        void shortenClearances(const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k, const OpenMM::Vec3& l);
        /**
         * Call visit(near entry, position: the image nearest the flip) for the near particles in the collision
         * cells within reach of the bounding box of i, j, k, l, until it returns true (then true).
         */
        bool forNearby(const OpenMM::Vec3& i, const OpenMM::Vec3& j, const OpenMM::Vec3& k, const OpenMM::Vec3& l,
                       double reach, const std::function<bool(int, const OpenMM::Vec3&)>& visit);
        int n[3] = {1, 1, 1};
    } veto;
    std::vector<double> nearState; // their positions and velocities, kept while the others stream
    long long membraneBounces = 0;
    std::vector<mpcd::CollisionStats> stats;  // per-thread collision sums of the current step
    double stressKinetic = 0, stressCollisional = 0;
    long long stressSteps = 0;
    mpcd::CellList cells, soluteCells, imageCells;
    mpcd::BulkCollision bulkCollision; // the sort-free collision of the bulk
    mpcd::ParticleStorage images; // wall images (virtual particles) of the current collision
};

} // namespace VesiclePlugin

#endif
