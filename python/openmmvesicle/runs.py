"""Runs in a few lines: reduced parameters in, a ready ``openmm.app.Simulation`` out (docs/model.md sections 3-7).

    from openmmvesicle import runs
    simulation = runs.shear(0.5, taus=2)     # the vesicle prepared (and cached) and everything in place
    simulation.step(simulation.steps)        # or simulation.advance(), which resumes from its checkpoint
    print(simulation.summary())

Units as the paper's: a = 1 nm, m = 1 amu, kT = 1 kJ/mol; n = 10, alpha = 130 degrees, h = 0.1 ps, dt = h/20,
kappa = 20 kT, V* = 0.59. The time unit is tau = eta0 R0^3 / kappa (about 80 ps). dt = h/20 is the default and
stays so: h/10 would save about 4 % of a coupled step but heats the vertices by 1.9 % instead of 0.8 %
(docs/performance.md). A shear run of the 500-vertex discocyte costs 22-27 s of wall time per tau on 2 threads
of a 2-vCPU machine (26.6 s measured on 2026-12-21, 27.5 s for the build before the clearance look-ups' hint).
"""
import math
import os

import numpy as np
import openmm
import openmm.app as app

from . import analysis, builders, calibration, flows, io, mesh, reporters

__all__ = ["Run", "prepared_vesicle", "shear", "capillary", "membrane_topology"]

KT = 1.0
H = 0.1
DT = H / 20
KAPPA = 20.0
ALPHA = math.radians(130)
DENSITY = 10


class Run(app.Simulation):
    """An ``openmm.app.Simulation`` prepared for a vesicle run, with its reporters attached and: ``steps`` (MD steps
    for the requested time), ``tau`` (ps), ``force`` (the MembraneForce), ``csv`` (the VesicleReporter's file),
    ``parameters`` (what was asked for and derived: R0, eta0, flip rate, eta*_mb, ...) and ``checkpoint`` (a file
    for :meth:`advance`, or None)."""

    def advance(self, every=None):
        """Run to ``steps``. With a ``checkpoint`` file (see :func:`shear`): resume from it if it exists, and save it
        every ``every`` steps (default: 20 times per run) and at the end, so that a run killed at any moment
        continues from its last checkpoint exactly as if it had not been stopped. Returns the number of MD steps it
        ran (0 for a run that its checkpoint shows finished)."""
        sim = self
        if self.checkpoint:
            if os.path.exists(self.checkpoint):
                io.load_checkpoint(sim, self.checkpoint, legacy=True)
            # Atomic files that hold the triangles (io.CheckpointReporter), not openmm.app.CheckpointReporter's.
            sim.reporters.append(io.CheckpointReporter(self.checkpoint, int(every or max(1, self.steps // 20))))
        remaining = max(0, self.steps - sim.currentStep)
        if remaining > 0:
            sim.step(remaining)
        if self.checkpoint:
            io.save_checkpoint(sim, self.checkpoint)
        return remaining

    def summary(self, fraction=0.5):
        """Motion, mean inclination and asphericity over the last ``fraction`` of the reporter's rows."""
        rows = [r for r in reporters.read_rows(self.csv) if r["membrane"] == "0"]
        if len(rows) < 3:
            return {"motion": "too short to say", "rows": len(rows)}
        tail = rows[int(len(rows) * (1 - fraction)):]
        t = np.array([float(r["time_ps"]) for r in tail])
        theta = np.array([float(r["inclination"]) for r in tail])
        alpha = np.array([float(r["asphericity"]) for r in tail])
        motion = analysis.classify_motion(t, theta) if len(tail) >= 3 else "too short to say"
        out = {"motion": motion, "inclination_mean": float(theta.mean()), "inclination_std": float(theta.std()),
               "asphericity_mean": float(alpha.mean()), "rows": len(rows)}
        counts = [int(r["inside"]) for r in rows if r.get("inside")]
        if counts:
            out["inside_first"], out["inside_last"] = counts[0], counts[-1]
            out["inside_constant"] = len(set(counts)) == 1
        return out


def prepared_vesicle(vertices=500, shape="discocyte", reduced_volume=0.59, path=None, seed=1):
    """The deflated vesicle (positions, triangles): made once by ``builders.deflate`` (a Langevin run without
    solvent) and kept in ``path`` (default ``vesicle_<shape>_v<V*>_<N>.npz`` in the working directory)."""
    path = path or "vesicle_%s_v%03d_%d.npz" % (shape, round(100 * reduced_volume), vertices)
    if os.path.exists(path):
        x, t, _ = io.load_vesicle(path)
        return x, t
    v, t = builders.sphere(vertices)
    x, t = builders.deflate(v, t, reduced_volume, steps=20000, hold=20000, seed=seed, shape=shape)
    io.save_vesicle(path, x, t, reduced_volume=reduced_volume, shape=shape)
    return x, t


def membrane_topology(n):
    """An openmm.app.Topology of n particles (one chain, one residue "MEM" of atoms "V"): what a Simulation of a
    membrane System needs."""
    top = app.Topology()
    residue = top.addResidue("MEM", top.addChain())
    for _ in range(n):
        top.addAtom("V", None, residue)
    return top


def _finish(system, x, force, integrator, tau, taus, output, platform, threads, seed, mesh_every, parameters,
            checkpoint=None):
    plat = openmm.Platform.getPlatformByName(platform)
    properties = {"Threads": str(threads)} if threads and platform == "CPU" else {}
    simulation = Run(membrane_topology(len(x)), system, integrator, plat, properties)
    simulation.context.setPositions(x)
    simulation.context.setVelocitiesToTemperature(KT / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
        openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), seed)
    steps = int(round(taus * tau / DT))
    every = max(1, min(int(round(0.05 * tau / DT)), steps))   # at least one report, even in a short run
    csv = output + ".csv"
    resume = checkpoint is not None and os.path.exists(checkpoint)
    # The solvent inside is counted once per tau (20 reports): the count is a pass over all of it.
    simulation.reporters.append(reporters.VesicleReporter(csv, every, force, tau=tau, inside=True, progress=True,
                                                          totalSteps=steps, insideEvery=20, append=resume))
    if mesh_every:
        simulation.reporters.append(reporters.MeshReporter(output, int(mesh_every), force, append=resume))
    simulation.steps, simulation.tau, simulation.force, simulation.csv = steps, tau, force, csv
    simulation.parameters, simulation.checkpoint = parameters, checkpoint
    return simulation


def _flip_rate(eta_mb_star, flip_rate, eta0, r0):
    if eta_mb_star is not None:
        return calibration.flip_rate(eta_mb_star, eta0, r0)
    return flip_rate


def shear(shear_rate_star, taus=2.0, eta_mb_star=None, flip_rate=30.0, vertices=500, shape="discocyte",
          box=(36, 20, 24), vesicle=None, output=None, platform="CPU", threads=None, seed=3, mesh_every=None,
          checkpoint=None, symmetry_axis="gradient", viscosity_ratio=1.0, rbc=False, collision="SRD"):
    """A V* = 0.59 vesicle in Lees-Edwards simple shear at reduced rate gamma* = gamma tau (flow x, gradient z).

    eta_mb_star (the calibrated membrane viscosity) or flip_rate (bond-flip attempts per bond per ps; default 30:
    near the floor of the calibration, eta*_mb = 0.35 in the solvent) sets the membrane viscosity; ``vesicle`` a prepared npz file
    (default: made and cached by :func:`prepared_vesicle`); ``output`` the prefix of the reporters' files
    (default ``shear_<gamma*>``); ``mesh_every`` writes VTK frames every that many steps (None: none);
    ``checkpoint`` a file that :meth:`Run.advance` resumes from and saves to (the reporters then append);
    ``symmetry_axis`` where the vesicle's shortest axis (a discocyte's axis of symmetry) starts: "gradient" (z,
    the default: the disc lies in the flow-vorticity plane, its long axis along the flow, and the flow tilts it
    into the tank-treading orientation of an oblate vesicle, its axis of symmetry in the flow-gradient plane) or
    "vorticity" (y: the disc lies in the flow-gradient plane, where the flow stretches it within its plane, and it
    turns prolate at about half the shear rate). The default box is 20 nm along the vorticity y, room for the
    disc's diameter (14 nm for the papers' vesicle) plus the 1 nm that MPCDIntegrator keeps between a membrane
    and its periodic images. ``viscosity_ratio`` lambda = eta_in / eta_out gives the solvent inside the membrane
    its own mass (:func:`openmmvesicle.flows.mass_for_viscosity_ratio`; tau and gamma* stay those of the outside
    fluid; the membrane viscosity's calibration is the single fluid's). ``rbc=True`` adds the red blood cell's
    spring network (mu R0^2 / kappa = 5.5) to the vesicle. ``collision`` the solvent's collision rule: "SRD" (the
    papers', default), "SRD+a", "MPC-AT" or "MPC-AT+a" (with the angular-momentum correction, which fluids of
    different viscosity need: docs/model.md section 3); eta0 and so tau are that rule's
    (:func:`openmmvesicle.flows.collision_viscosity`), and eta_mb_star is accepted only with "SRD", in which the
    membrane viscosity was calibrated (give ``flip_rate`` with the others).
    Returns a :class:`Run` (an openmm.app.Simulation)."""
    if vesicle is not None:
        x, t, _ = io.load_vesicle(vesicle)
    else:
        x, t = prepared_vesicle(vertices, shape)
    r0 = analysis.equivalent_radius(mesh.area(x, t))
    rule, eta0 = _collision(collision, eta_mb_star)
    tau = eta0 * r0 ** 3 / (KAPPA * KT)
    rate = _flip_rate(eta_mb_star, flip_rate, eta0, r0)
    interval = int(round(H / DT))
    if symmetry_axis not in ("vorticity", "gradient"):
        raise ValueError("shear: symmetry_axis must be 'vorticity' or 'gradient', got %r" % (symmetry_axis,))
    shortest = 1 if symmetry_axis == "vorticity" else 2
    extra = {"shear_modulus": 5.5 * KAPPA * KT / r0 ** 2} if rbc else {}
    system, x, force = builders.vesicle_system(builders.align(x, longest=0, shortest=shortest), t, box, kT=KT,
                                               kappa=KAPPA,
                                               flips=(rate * interval * DT, interval), **extra)
    force.setBondFlipSeed(seed)
    integrator = _integrator(seed, rule)
    integrator.setShearRate(shear_rate_star / tau)
    parameters = {"shear_rate_star": shear_rate_star, "R0": r0, "tau": tau, "eta0": eta0, "flip_rate": rate,
                  "eta_mb_star": eta_mb_star, "vertices": len(x), "box": tuple(box), "rbc": rbc, "collision": collision,
                  "viscosity_ratio": viscosity_ratio,
                  "mass_inside": _viscosity_contrast(integrator, viscosity_ratio, rule)}
    return _finish(system, x, force, integrator, tau, taus, output or "shear_%g" % shear_rate_star, platform,
                   threads, seed, mesh_every, parameters, checkpoint)


def capillary(mean_velocity_star, taus=2.0, radius=8.0, eta_mb_star=None, flip_rate=30.0, rbc=False, vertices=500,
              length=40.0, vesicle=None, output=None, platform="CPU", threads=None, seed=3, mesh_every=None,
              checkpoint=None, viscosity_ratio=1.0, collision="SRD"):
    """A V* = 0.59 vesicle (or, with ``rbc=True``, an RBC: mu R0^2 / kappa = 5.5) in Poiseuille flow through a
    capillary of ``radius`` (nm) along z, driven by a body force chosen so that the mean velocity of the empty
    capillary is v_m = mean_velocity_star R_cap / tau; the other parameters (``viscosity_ratio`` and
    ``collision`` too) as in :func:`shear`. Returns a
    :class:`Run` (an openmm.app.Simulation)."""
    if vesicle is not None:
        x, t, _ = io.load_vesicle(vesicle)
    else:
        x, t = prepared_vesicle(vertices)
    r0 = analysis.equivalent_radius(mesh.area(x, t))
    rule, eta0 = _collision(collision, eta_mb_star)
    tau = eta0 * r0 ** 3 / (KAPPA * KT)
    rate = _flip_rate(eta_mb_star, flip_rate, eta0, r0)
    vm = mean_velocity_star * radius / tau
    # Poiseuille: v_max = n m g R^2 / (4 eta), v_m = v_max / 2.
    g = 8 * eta0 * vm / (DENSITY * 1.0 * radius ** 2)
    side = 2 * math.ceil(radius + 2)
    interval = int(round(H / DT))
    extra = {"shear_modulus": 5.5 * KAPPA * KT / r0 ** 2} if rbc else {}
    system, x, force = builders.vesicle_system(builders.align(x, longest=2), t, (side, side, length), kT=KT,
                                               kappa=KAPPA, flips=(rate * interval * DT, interval),
                                               capillary_radius=radius, **extra)
    force.setBondFlipSeed(seed)
    integrator = _integrator(seed, rule)
    integrator.setCapillary(radius)
    integrator.setBodyAcceleration(0, 0, g)
    parameters = {"mean_velocity_star": mean_velocity_star, "R0": r0, "tau": tau, "eta0": eta0, "flip_rate": rate,
                  "eta_mb_star": eta_mb_star, "rbc": rbc, "acceleration": g, "radius": radius, "collision": collision,
                  "viscosity_ratio": viscosity_ratio,
                  "mass_inside": _viscosity_contrast(integrator, viscosity_ratio, rule)}
    return _finish(system, x, force, integrator, tau, taus, output or "capillary_%g" % mean_velocity_star,
                   platform, threads, seed, mesh_every, parameters, checkpoint)


COLLISIONS = {"SRD": ("SRD", False), "SRD+a": ("SRD", True), "MPC-AT": ("MPC-AT", False),
              "MPC-AT+a": ("MPC-AT", True)}


def _collision(collision, eta_mb_star):
    """(rule, angular_momentum) of a ``collision`` name and the solvent's viscosity eta0 under it."""
    if collision not in COLLISIONS:
        raise ValueError("collision must be one of %s, got %r" % (", ".join(COLLISIONS), collision))
    if eta_mb_star is not None and collision != "SRD":
        raise ValueError("eta_mb_star: the membrane viscosity was calibrated in the SRD solvent; with collision=%r "
                         "give flip_rate instead" % (collision,))
    rule = COLLISIONS[collision]
    return rule, flows.collision_viscosity(DENSITY, KT, 1.0, H, ALPHA, rule[0], rule[1])[2]


def _viscosity_contrast(integrator, viscosity_ratio, rule=("SRD", False)):
    """Give the solvent inside the membrane the mass of the viscosity ratio lambda = eta_in / eta_out under the
    collision ``rule`` (1: one species); returns that mass (amu)."""
    if not (viscosity_ratio > 0 and math.isfinite(viscosity_ratio)):
        raise ValueError("viscosity_ratio must be positive and finite, got %r" % (viscosity_ratio,))
    if viscosity_ratio == 1.0:
        return 1.0
    mass = flows.mass_for_viscosity_ratio(viscosity_ratio, 1.0, DENSITY, KT, H, ALPHA, angular_momentum=rule[1],
                                          rule=rule[0])
    integrator.setSolventMassInside(mass)
    return mass


def _integrator(seed, rule=("SRD", False)):
    from . import MPCDIntegrator
    integrator = MPCDIntegrator(KT, H, ALPHA, DT)
    integrator.setSolventDensity(DENSITY)
    integrator.setThermostat(True)
    if rule[0] == "MPC-AT":
        integrator.setCollisionRule(MPCDIntegrator.AndersenThermostat)
    integrator.setAngularMomentumConservation(rule[1])
    integrator.setRandomNumberSeed(seed)
    return integrator
