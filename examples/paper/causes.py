#!/usr/bin/env python3
"""Why our shear results differ from the paper's: the runs that test each suspected cause, with seeds enough to
give each effect an error.

Eight parts, each a resumable sweep (``openmmvesicle.sweep``) under ``runs/causes_<part>/``:

- ``threshold``: the discocyte-to-prolate threshold at the lowest membrane viscosity (eta*_mb = 0.4, the floor of
  the calibration) from gamma* = 0.5, 0.75, 1.0, 1.5 with several seeds, each run up to ``--taus`` (default 20)
  in pieces of 2 tau. A run stops early (after at least 6 tau) once it is a settled prolate, or has been a prolate
  for 4 tau since its onset (at this eta*_mb no prolate has turned back in any run). The threshold is the rate at which half of the
  seeds have turned within the run length, with a binomial error on each rate's fraction.
  Every row says whether the run settled (``analysis.settled`` on alpha over the last quarter, at least 2 tau):
  a run that has not settled is reported as not settled, never as a final state.
- ``orientation``: the same from a discocyte whose axis of symmetry starts along the gradient (the disc in the
  flow-vorticity plane, tilted by the flow) instead of along the vorticity (the disc in the flow-gradient plane,
  the default of runs.shear), in a box 20 nm wide along the vorticity.
- ``relaxation``: the viscosity that governs a vesicle's shape, measured from the thermal fluctuations of a
  quasi-spherical vesicle (V* = 0.98) at rest in the same solvent, with the same membrane and flips: the l = 2
  shape modes' autocorrelation decays at omega_2 with omega_2 <|u_2m|^2> = kT / (eta_eff R^3 Z_2) (Milner and
  Safran 1987), whatever the tension; Z_2 = 55/6 without membrane viscosity (plus the membrane's own term). If the
  flow's drive on our discocyte were 4-5 times too strong for its eta0 (as the phenomenological fit's A and
  zeta_alpha suggest), eta_eff would come out 4-5 times eta0.
- ``spectrum``: the bending rigidity that the shapes feel, kappa_eff, from the static spectrum <|u_lm|^2> of the
  same quasi-sphere's thermal fluctuations, l = 2 .. 7 (membrane alone under Langevin friction: a property of the
  Boltzmann distribution); the reduced shear rate scales as 1/kappa, so a membrane softer than its nominal
  kappa = 20 kT would turn prolate at a lower nominal gamma*.
- ``figure2``: item 4's two rates (eta*_mb = 1.62, gamma* = 1.84 and 2.76, from the prolate) in a box 1.5 times
  the default in every direction.
- ``free_energy``: the restoring force of the shape, dF/dalpha, in umbrella windows on the asphericity as item 7's
  (``paper.equilibrium_task``: the membrane alone under Langevin friction, 500 vertices, kappa = 20 kT, V* = 0.59)
  but 10 times longer (``--steps``, default 300,000 MD steps = 1.5 ns) and from both shapes at every alpha0, with
  two seeds: does the discocyte's branch (the one the flow has to climb) hold, and is the hysteresis between the
  branches real? Each window gives dF/dalpha = -k (<alpha> - alpha0) at its <alpha>; the error is k times the
  standard error of <alpha> (10 blocks), the spread between the seeds a second measure of it.
- ``profile``: the shear rate the vesicle feels (hypothesis 5): the solvent's mean v_x in 1 nm slabs along the
  gradient with the discocyte in the box (the new setup, eta*_mb = 0.4), every 0.05 tau from ``--from`` tau on;
  the slopes over the 8 nm around the vesicle's centre plane and over the rest of the box, against the imposed rate
  (errors from 4 blocks in time).
- ``drive``: the flow's drive on the discocyte's shape in the first tau (hypothesis 2), from the traces of the
  runs above (no new runs): in the paper's model zeta_alpha d alpha/dt = -dF/dalpha + A gamma* sin 2 theta, so over
  tau DRIVE_WINDOW (theta nearly constant, alpha still near its start) the slope of alpha(t) against
  X = gamma* <sin 2 theta> across the runs is A / zeta_alpha, and its intercept -F'/zeta_alpha (a least-squares
  line; errors from the scatter of the runs about it). For the recorded setup (axis of symmetry along the vorticity:
  item 2's runs at eta*_mb = 0.4 and ``threshold``'s, those whose alpha stays below DRIVE_ALPHA) and for
  ``orientation``'s (axis along the gradient), against the paper's A / zeta_alpha = 12 / 100.
- ``rest_shapes``: the discretization (hypothesis 2): the prolate's rest shape (item 1's run: the membrane alone
  under Langevin friction, no bias) at 1,000 and 2,000 vertices (mean bond 1 nm, so R0 grows as sqrt(N)) against
  item 1's 0.708 at 500 and the paper's about 0.8.
- ``oscillation``: phase (iv), tumbling with shape oscillations: item 5's runs from the discocyte at
  eta*_mb = 3 and gamma* = 2.5, 3.0 (the new setup), which turn prolate and then start to tilt back and lose
  their length as their 20 tau end, continued to ``--taus`` (default 40) from their checkpoints; per run the
  half turns of the long axis and the prolate's returns towards a discocyte (``shape_cycles``).
- ``capillary``: the mean velocity v_m of the solvent with the fluid vesicle inside (item 6's labels are the empty
  capillary's Poiseuille value for the same body force), over tau 1-3 from the discocyte.

Usage (from examples/paper/, PY = PYTHONPATH=../../build/lib/python3/dist-packages /usr/bin/python3):
    PY causes.py threshold [--seeds 11 12 13] [--rates 0.5 0.75 1.0 1.5] [--taus 20] [--workers 2]
    PY causes.py orientation [--rates 1.0 1.5 2.0 0.75]
    PY causes.py relaxation [--seeds 11 12 13] [--length 1500]
    PY causes.py capillary [--seeds 11]
    PY causes.py spectrum [--seeds 11 12] [--length 4000]
    PY causes.py figure2 [--seeds 3 4 5] [--taus 60]
    PY causes.py free_energy [--seeds 11 12] [--alphas 0.2 0.3 0.4 0.5 0.6 0.7] [--steps 300000] [--ramp 0]
                             [--shapes discocyte prolate] [--vertices 500]
    PY causes.py profile [--rates 1.0] [--seeds 11] [--taus 3]
    PY causes.py oscillation [--rates 2.5 3.0] [--seeds 3] [--taus 40]
    PY causes.py threshold --plot-only
Writes results/causes_threshold.csv, results/causes_relaxation.csv and figures/causes.png.
"""
import argparse
import json
import math
import os
import time

import numpy as np

import paper
from openmmvesicle import analysis, flows, io, mesh, reporters, runs

ETA = 0.4
RATES = (0.5, 0.75, 1.0, 1.5)   # run in this order
SEEDS = (11, 12, 13)
PIECE = 2.0          # tau per piece: a run killed at any moment loses at most one checkpoint interval of it
EARLY = 6.0          # tau: no early stop before this
HOLD = 4.0           # tau as a prolate after the onset that end a run early


def advance_in_pieces(directory, max_taus, make_run, stop=None):
    """A shear run to ``max_taus`` in pieces of PIECE tau, resumed from its checkpoint in ``directory`` (its trace,
    ``trace.csv`` there, tells how far it got): make_run(taus) gives the Run to that length, and after each piece
    stop(run, taus) may end it early. Returns (the MD steps simulated now, the last Run or None if nothing was
    left)."""
    simulated, taus, run = 0, 0.0, None
    trace = os.path.join(directory, "trace.csv")
    if os.path.exists(trace):
        t, _, _ = paper.trace(trace)
        taus = PIECE * math.floor(t[-1] / PIECE + 1e-6) if len(t) else 0.0
    while taus < max_taus - 1e-9:
        taus = min(max_taus, taus + PIECE)
        run = make_run(taus)
        simulated += run.advance()
        if stop is not None and stop(run, taus):
            break
    return simulated, run


def threshold_task(point):
    """One shear run from the discocyte (a sweep task): point = {eta_mb_star, shear_rate_star, seed, max_taus}
    (+ "box", "symmetry_axis": runs.shear's); runs in pieces of PIECE tau from the checkpoint in its directory, stopping early once it is a
    settled prolate. Returns paper.describe's row plus settled, drift, noise, the onset of the prolate and
    whether the run turned."""
    d = point["directory"]
    start = time.time()

    def make_run(taus):
        return runs.shear(point["shear_rate_star"], taus=taus, eta_mb_star=point["eta_mb_star"],
                          vesicle=paper.vesicle("discocyte"), output=os.path.join(d, "trace"),
                          threads=int(os.environ.get("PAPER_THREADS", "1")), seed=point["seed"],
                          checkpoint=os.path.join(d, "run.chk"), box=tuple(point.get("box", paper.SHEAR_BOX)),
                          symmetry_axis=point.get("symmetry_axis", "vorticity"))

    def stop(run, taus):
        t, alpha, theta = paper.trace(run.csv)
        row = paper.describe(t, alpha, theta, tail=0.25)
        turned_at = paper.prolate_onset(t, alpha)
        # Turned and prolate for HOLD tau since: the question "turned within the run length" is answered (at this
        # eta*_mb no prolate has turned back); whether its shape has settled is reported as it is.
        return taus >= EARLY and ((row["settled"] and row["final_shape"] == "prolate") or
                                  (not math.isnan(turned_at) and t[-1] - turned_at >= HOLD))

    simulated, run = advance_in_pieces(d, point["max_taus"], make_run, stop)
    t, alpha, theta = paper.trace(os.path.join(d, "trace.csv"))
    row = paper.describe(t, alpha, theta, tail=0.25)
    row.update({"onset_tau": round(paper.prolate_onset(t, alpha), 3), "turned": int(row["final_shape"] == "prolate"),
                "seconds_per_tau": paper.seconds_per_tau(start, simulated, run)})
    return row


def threshold_points(rates, seeds, taus):
    # The rates in the order given (the sweep runs them so: the ones next to the transition first).
    return [{"eta_mb_star": ETA, "shear_rate_star": g, "seed": s, "max_taus": taus} for g in rates for s in seeds]


def rows_from_traces(name, points):
    """The rows of the threshold runs from their traces (finished or not; ``finished``: the sweep has its row,
    i.e. the run reached its length or stopped early as a prolate), with each point's parameters."""
    directory = os.path.join(paper.RUNS, name)
    done = {r["point"] for r in paper.sweep.load_results(directory)}
    rows = []
    for point in points:
        trace = os.path.join(directory, paper.sweep._folder(point), "trace.csv")
        if not os.path.exists(trace):
            continue
        t, alpha, theta = paper.trace(trace)
        if len(t) < 8:
            continue
        row = dict(point)
        row.setdefault("symmetry_axis", "vorticity")
        row.update(paper.describe(t, alpha, theta, tail=0.25))
        row.update({"onset_tau": round(paper.prolate_onset(t, alpha), 3), "turned": int(row["final_shape"] == "prolate"),
                    "finished": int(paper.sweep.point_key(point) in done), "trace": trace})
        rows.append(row)
    return rows


# ---------------------------------------------------------------------------------------------------------------
# relaxation of a quasi-spherical vesicle's l = 2 shape modes

QUASI_SPHERE = 0.98
RELAX_BOX = (24, 24, 24)
LARGE_BOX = (54, 24, 36)         # 1.5 times the items' (36, 16, 24) in every direction


class RowReporter:
    """An openmm.app reporter that appends one CSV row (``header``'s columns, from :meth:`values`) every
    ``interval`` steps, and starts the file anew unless ``append`` (a resumed run) and it exists."""
    header = ""
    positions = velocities = False

    def __init__(self, path, interval, append=False):
        self._path, self._interval = path, int(interval)
        if not append or not os.path.exists(path):
            with open(path, "w") as f:
                f.write(self.header + "\n")

    def describeNextReport(self, simulation):
        return (self._interval - simulation.currentStep % self._interval, self.positions, self.velocities, False,
                False, None)

    def report(self, simulation, state):
        with open(self._path, "a") as f:
            f.write(",".join("%.7g" % v for v in self.values(simulation, state)) + "\n")


class ModeReporter(RowReporter):
    """Time (ps), R (nm) and the five l = 2 amplitudes u_2m of membrane 0."""
    header = "time_ps,radius,u2m2,u2m1,u20,u21,u22"
    positions = True

    def values(self, simulation, state):
        import openmm
        x = state.getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        radius, u = analysis.shape_modes(x, l=2)
        return [state.getTime().value_in_unit(openmm.unit.picosecond), radius] + list(u)


def quasi_sphere():
    path = os.path.join(paper.HERE, "data", "vesicle_quasisphere_v%03d.npz" % round(100 * QUASI_SPHERE))
    if not os.path.exists(path):
        runs.prepared_vesicle(500, "prolate", reduced_volume=QUASI_SPHERE, path=path)
    return path


def autocorrelation(u, lags):
    u = u - u.mean(axis=0)
    return np.array([np.mean(np.sum(u[:len(u) - k] * u[k:], axis=1)) / u.shape[1] for k in lags])


def relaxation_fit(time_ps, u, first=2.0, last_fraction=0.3):
    """Fit C(t) = A exp(-omega t) to the mean autocorrelation of the modes over lags from ``first`` ps to where C
    has fallen to ``last_fraction`` of C(first); returns (A, omega) and the lags and C used."""
    dt = float(np.median(np.diff(time_ps)))
    lags = np.arange(0, int(len(u) / 5))
    c = autocorrelation(u, lags)
    k0 = int(round(first / dt))
    stop = k0 + 1 + int(np.argmax(c[k0 + 1:] < last_fraction * c[k0])) if np.any(c[k0 + 1:] < last_fraction * c[k0]) \
        else len(c)
    sel = slice(k0, max(stop, k0 + 4))
    slope, intercept = np.polyfit(lags[sel] * dt, np.log(np.clip(c[sel], 1e-30, None)), 1)
    return math.exp(intercept), -slope, lags * dt, c


def relaxation_task(point):
    """A quasi-spherical vesicle at rest in the solvent (a sweep task): point = {eta_mb_star, seed, length (ps),
    equilibrate (ps)}; runs.shear at gamma* = 0 in a 24 nm cube (Lees-Edwards at rate 0: the shear runs' own
    code path), the l = 2 modes every 0.5 ps; resumable in pieces of 250 ps. Returns the static amplitude A, the
    decay rate omega of the l = 2 autocorrelation (errors from 4 blocks) and eta_eff / eta0."""
    d = point["directory"]
    modes = os.path.join(d, "modes.csv")
    start, total = time.time(), point["equilibrate"] + point["length"]
    done = 0.0
    if os.path.exists(modes):
        rows = reporters.read_rows(modes)
        done = float(rows[-1]["time_ps"]) if rows else 0.0
    while done < total - 1e-6:
        target = min(total, done + 250.0)
        probe = runs.shear(0.0, taus=1.0, eta_mb_star=point["eta_mb_star"], vesicle=quasi_sphere(),
                           output=os.path.join(d, "trace"), threads=int(os.environ.get("PAPER_THREADS", "1")),
                           seed=point["seed"], checkpoint=os.path.join(d, "run.chk"), box=RELAX_BOX)
        probe.steps = int(round(target / runs.DT))
        resumed = os.path.exists(probe.checkpoint)
        probe.reporters.append(ModeReporter(modes, int(round(0.5 / runs.DT)), append=resumed))
        probe.advance(every=int(round(50.0 / runs.DT)))
        done = probe.currentStep * runs.DT
    rows = reporters.read_rows(modes)
    tp = np.array([float(r["time_ps"]) for r in rows])
    keep = tp >= point["equilibrate"]
    u = np.array([[float(r[k]) for k in ("u2m2", "u2m1", "u20", "u21", "u22")] for r in rows])[keep]
    radius = float(np.mean([float(r["radius"]) for r in rows]))
    a, omega, _, _ = relaxation_fit(tp[keep], u)
    blocks = [relaxation_fit(tp[keep][b], u[b]) for b in np.array_split(np.arange(len(u)), 4)]
    a_err = float(np.std([b[0] for b in blocks], ddof=1) / 2)
    w_err = float(np.std([b[1] for b in blocks], ddof=1) / 2)
    eta0 = flows.srd_viscosity(runs.DENSITY, runs.KT, 1.0, runs.H, runs.ALPHA)[2]
    z2 = 55.0 / 6.0
    eta_eff = runs.KT / (omega * a * radius ** 3 * z2)
    rel = math.hypot(a_err / a, w_err / omega)
    return {"radius": round(radius, 4), "amplitude": a, "amplitude_error": a_err, "omega_per_ps": omega,
            "omega_error": w_err, "eta_eff_over_eta0_no_membrane_term": round(eta_eff / eta0, 4),
            "eta_eff_error": round(eta_eff / eta0 * rel, 4), "samples": int(len(u)),
            "seconds_per_ps": round((time.time() - start) / max(1e-9, point["length"]), 2)}


# ---------------------------------------------------------------------------------------------------------------
# the bending rigidity the shapes feel: the static spectrum of the quasi-sphere

SPECTRUM_LMAX = 7


def spectrum_fit(l, power, power_error):
    """Fit <|u_l|^2> = kT / (kappa (l-1)(l+2)[l(l+1) + sigma]) + c (c: the mesh's white noise) to the mean power of
    each degree; returns (kappa / kT, sigma, c) and their standard errors."""
    from scipy.optimize import curve_fit
    l = np.asarray(l, dtype=float)

    def model(l, kappa, sigma, c):
        return 1.0 / (kappa * (l - 1) * (l + 2) * (l * (l + 1) + sigma)) + c

    values, covariance = curve_fit(model, l, power, p0=(20.0, 1.0, 1e-6), sigma=power_error, absolute_sigma=True)
    return values, np.sqrt(np.diag(covariance))


def spectrum_task(point):
    """The membrane alone (no solvent; Langevin friction 1/ps, flips at the rate of eta*_mb) of the V* = 0.98
    quasi-sphere, kappa = 20 kT (a sweep task): point = {eta_mb_star, seed, length (ps), equilibrate (ps)}; the
    amplitudes u_lm up to l = SPECTRUM_LMAX every 0.5 ps. The static spectrum is a property of the Boltzmann
    distribution alone, so the solvent is not needed for it. Returns the fitted kappa_eff / kT and tension with
    their errors (each degree's power with its error from 10 blocks)."""
    import openmm
    from openmmvesicle import MPCDIntegrator, builders, calibration
    d = point["directory"]
    out = os.path.join(d, "spectrum.npz")
    dt = runs.DT
    if not os.path.exists(out):
        x, t, _ = io.load_vesicle(quasi_sphere())
        r0 = analysis.equivalent_radius(mesh.area(x, t))
        eta0 = flows.srd_viscosity(runs.DENSITY, runs.KT, 1.0, runs.H, runs.ALPHA)[2]
        rate = calibration.flip_rate(point["eta_mb_star"], eta0, r0)
        size = float(math.ceil(2 * np.ptp(x, axis=0).max() + 4))
        system, x, force = builders.vesicle_system(x, t, (size, size, size), kT=runs.KT, kappa=runs.KAPPA,
                                                   flips=(rate * 20 * dt, 20))
        force.setBondFlipSeed(int(point["seed"]))
        integrator = MPCDIntegrator(runs.KT, 20 * dt, math.pi / 2, dt)
        integrator.setSolventDensity(0)
        integrator.setFriction(1.0)
        integrator.setRandomNumberSeed(int(point["seed"]))
        context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("CPU"), {"Threads": "1"})
        context.setPositions(x)
        context.setVelocitiesToTemperature(runs.KT / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
            openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), int(point["seed"]))
        integrator.step(int(round(point["equilibrate"] / dt)))
        every = int(round(0.5 / dt))
        power = []
        start = time.time()
        for _ in range(int(round(point["length"] / 0.5))):
            integrator.step(every)
            p = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
            _, u = analysis.shape_spectrum(p, SPECTRUM_LMAX)
            power.append([np.mean(u[l] ** 2) for l in range(2, SPECTRUM_LMAX + 1)])
        np.savez(out, power=np.array(power), seconds=time.time() - start)
    data = np.load(out)
    power = data["power"]
    blocks = np.array([b.mean(axis=0) for b in np.array_split(power, 10)])
    mean, error = blocks.mean(axis=0), blocks.std(axis=0, ddof=1) / math.sqrt(10)
    l = np.arange(2, SPECTRUM_LMAX + 1)
    (kappa, sigma, c), (dk, ds, dc) = spectrum_fit(l, mean, error)
    row = {"kappa_eff_over_kT": round(float(kappa), 3), "kappa_error": round(float(dk), 3),
           "tension_reduced": round(float(sigma), 3), "tension_error": round(float(ds), 3),
           "noise_floor": float(c), "samples": int(len(power)), "seconds": round(float(data["seconds"]), 1)}
    for k, li in enumerate(l):
        row["power_l%d" % li] = float(mean[k])
        row["power_error_l%d" % li] = float(error[k])
    return row


# ---------------------------------------------------------------------------------------------------------------
# the mean velocity in the capillary with the vesicle inside

class TauRowReporter(RowReporter):
    """A RowReporter whose rows start with the time in units of ``tau`` (ps)."""

    def __init__(self, path, interval, tau, append=False):
        super().__init__(path, interval, append)
        self._tau = tau

    def t_over_tau(self, state):
        import openmm
        return state.getTime().value_in_unit(openmm.unit.picosecond) / self._tau


class FlowReporter(TauRowReporter):
    """t/tau, the mean solvent velocity along the capillary (all particles, inside and outside the membrane: the
    flux through a cross-section over the tube's area) and the vesicle's centroid velocity along it (nm/ps)."""
    header = "t_over_tau,solvent_vz,vesicle_vz"
    velocities = True

    def values(self, simulation, state):
        import openmm
        v = state.getVelocities(asNumpy=True).value_in_unit(openmm.unit.nanometer / openmm.unit.picosecond)
        solvent = simulation.integrator.getSolventVelocities()
        return [self.t_over_tau(state), float(np.mean(solvent[:, 2])), float(np.mean(v[:, 2]))]


class ProfileReporter(RowReporter):
    """t/tau and the solvent's mean v_x in each 1 nm slab along z (the gradient), in slab order."""
    velocities = False

    def __init__(self, path, interval, tau, slabs, append=False):
        self.header = "t_over_tau," + ",".join("vx%d" % k for k in range(slabs))
        super().__init__(path, interval, append)
        self._tau, self._slabs = tau, slabs

    def values(self, simulation, state):
        import openmm
        x = simulation.integrator.getSolventPositions()
        v = simulation.integrator.getSolventVelocities()
        k = np.minimum((x[:, 2] / (simulation.parameters["box"][2] / self._slabs)).astype(int), self._slabs - 1)
        sums = np.bincount(k, weights=v[:, 0], minlength=self._slabs)
        counts = np.bincount(k, minlength=self._slabs)
        return [state.getTime().value_in_unit(openmm.unit.picosecond) / self._tau] + list(sums / counts)


def profile_slopes(t, profiles, height, rate, start, centre_half=4.0):
    """(slope near the centre plane / rate, its error, slope elsewhere / rate, its error): straight-line fits to the
    mean profile over |z - Lz/2| < centre_half and over the rest (away from the Lees-Edwards plane by 1 nm), in
    4 blocks of the samples from t >= start."""
    z = (np.arange(profiles.shape[1]) + 0.5) * height / profiles.shape[1] - height / 2
    centre = np.abs(z) < centre_half
    outer = (np.abs(z) > centre_half + 1) & (np.abs(z) < height / 2 - 1)
    keep = t >= start
    out = []
    for region in (centre, outer):
        slopes = [np.polyfit(z[region], block.mean(axis=0)[region], 1)[0] / rate
                  for block in np.array_split(profiles[keep], 4)]
        out += [float(np.mean(slopes)), float(np.std(slopes, ddof=1) / 2)]
    return tuple(out)


def profile_task(point):
    """The flow profile with the discocyte in shear (a sweep task): point = {shear_rate_star, seed, taus,
    average_from} at eta*_mb = ETA in paper.SETUP; returns profile_slopes's ratios."""
    d = point["directory"]
    start = time.time()
    run = runs.shear(point["shear_rate_star"], taus=point["taus"], eta_mb_star=ETA, vesicle=paper.vesicle("discocyte"),
                     output=os.path.join(d, "trace"), threads=int(os.environ.get("PAPER_THREADS", "1")),
                     seed=point["seed"], checkpoint=os.path.join(d, "run.chk"), box=tuple(paper.SETUP["box"]),
                     symmetry_axis=paper.SETUP["symmetry_axis"])
    resumed = os.path.exists(run.checkpoint)
    path = os.path.join(d, "profile.csv")
    height = float(paper.SETUP["box"][2])
    run.reporters.append(ProfileReporter(path, int(round(0.05 * run.tau / runs.DT)), run.tau, int(height), resumed))
    steps = run.advance()
    rows = reporters.read_rows(path)
    t = np.array([float(r["t_over_tau"]) for r in rows])
    profiles = np.array([[float(r["vx%d" % k]) for k in range(int(height))] for r in rows])
    rate = point["shear_rate_star"] / run.tau
    c, ce, o, oe = profile_slopes(t, profiles, height, rate, point["average_from"])
    return {"centre_rate_ratio": round(c, 4), "centre_error": round(ce, 4), "outer_rate_ratio": round(o, 4),
            "outer_error": round(oe, 4), "samples": int((t >= point["average_from"]).sum()),
            "seconds_per_tau": paper.seconds_per_tau(start, steps, run)}


def capillary_flow_task(point):
    """The fluid vesicle of item 6 (V* = 0.59 discocyte on the axis, eta*_mb = 3, R_cap = 8 nm) at the body force of
    the empty capillary's v_m = label R_cap / tau (a sweep task): point = {vm_tau_over_rcap, seed, taus, average_from}.
    Returns the mean solvent velocity with the vesicle inside over t >= average_from tau, in units of R_cap / tau
    (the label is the empty tube's), its standard error from 4 blocks, and the vesicle's own mean velocity."""
    d = point["directory"]
    start = time.time()
    run = runs.capillary(point["vm_tau_over_rcap"], taus=point["taus"], radius=8.0, eta_mb_star=3.0,
                         vesicle=paper.vesicle("discocyte"), output=os.path.join(d, "trace"),
                         threads=int(os.environ.get("PAPER_THREADS", "1")), seed=point["seed"],
                         checkpoint=os.path.join(d, "run.chk"))
    resumed = os.path.exists(run.checkpoint)
    flow = os.path.join(d, "flow.csv")
    run.reporters.append(FlowReporter(flow, int(round(0.05 * run.tau / runs.DT)), run.tau, append=resumed))
    steps = run.advance()
    rows = reporters.read_rows(flow)
    t = np.array([float(r["t_over_tau"]) for r in rows])
    keep = t >= point["average_from"]
    scale = 8.0 / run.tau
    vz = np.array([float(r["solvent_vz"]) for r in rows])[keep] / scale
    vv = np.array([float(r["vesicle_vz"]) for r in rows])[keep] / scale
    blocks = np.array([b.mean() for b in np.array_split(vz, 4)])
    t_all, alpha, _ = paper.trace(run.csv)
    return {"vm_measured": round(float(vz.mean()), 4), "vm_error": round(float(blocks.std(ddof=1) / 2), 4),
            "vesicle_velocity": round(float(vv.mean()), 4),
            "asphericity_mean": round(float(alpha[t_all >= point["average_from"]].mean()), 4),
            "seconds_per_tau": paper.seconds_per_tau(start, steps, run)}


THRESHOLD_COLUMNS = ["eta_mb_star", "shear_rate_star", "symmetry_axis", "seed", "taus_simulated", "finished",
                     "final_shape", "turned", "settled", "asphericity_mean", "asphericity_error", "alpha_drift",
                     "alpha_noise", "onset_tau", "motion", "inclination_mean", "inclination_error"]


def plot(rows, table, crossing, error, png, name="causes_threshold"):
    plt = paper.pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6))
    for r in sorted(rows, key=lambda r: (float(r["shear_rate_star"]), int(r["seed"]))):
        t, alpha, _ = paper.trace(r["trace"])
        g = float(r["shear_rate_star"])
        colour = {0.5: "tab:blue", 0.75: "tab:orange", 1.0: "tab:green", 1.5: "tab:red", 2.0: "tab:purple"}.get(g, "k")
        left.plot(t, alpha, color=colour, lw=0.7, ls="-" if int(r["settled"]) else ":",
                  label=r"$\dot\gamma^*$ = %g" % g if int(r["seed"]) == min(int(q["seed"]) for q in rows) else None)
    left.set_xlabel(r"$t/\tau$")
    left.set_ylabel(r"$\alpha$")
    left.set_ylim(0, 1)
    left.legend(fontsize=7)
    left.set_title(r"%s, $\eta^*_{mb}$ = %g (dotted: not settled)" % (
        "axis of symmetry along the gradient" if name == "causes_orientation" else "from the discocyte", ETA),
        fontsize=8)
    g = [x[0] for x in table]
    right.errorbar(g, [x[3] for x in table], [x[4] for x in table], fmt="o-", capsize=3, label="ours")
    right.axvline(1.4, color="k", ls="--", lw=0.8, label=r"paper, $\eta^*_{mb}$ = 0")
    if not math.isnan(crossing):
        right.axvspan(crossing - error, crossing + error, color="tab:blue", alpha=0.15)
    right.set_xlabel(r"$\dot\gamma^*$")
    right.set_ylabel("fraction turned prolate")
    right.set_ylim(-0.05, 1.05)
    right.legend(fontsize=7)
    paper.save_figure(fig, png)


def plot_relaxation(directories, png):
    """The l = 2 autocorrelation of each relaxation run with its fit, and what eta_eff = eta0 and 4.5 eta0 would
    give with the run's own static amplitude."""
    plt = paper.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    eta0 = flows.srd_viscosity(runs.DENSITY, runs.KT, 1.0, runs.H, runs.ALPHA)[2]
    for k, d in enumerate(directories):
        rows = reporters.read_rows(os.path.join(d, "modes.csv"))
        tp = np.array([float(r["time_ps"]) for r in rows])
        keep = tp >= 100.0
        u = np.array([[float(r[c]) for c in ("u2m2", "u2m1", "u20", "u21", "u22")] for r in rows])[keep]
        radius = float(np.mean([float(r["radius"]) for r in rows]))
        a, omega, lag, c = relaxation_fit(tp[keep], u)
        sel = lag <= 4 / omega
        ax.semilogy(lag[sel], c[sel], ".", ms=3, label="run %d" % (k + 1))
        ax.semilogy(lag[sel], a * np.exp(-omega * lag[sel]), "-", lw=0.8, color="k" if k == 0 else None)
        if k == 0:
            for factor, style in ((1.0, "--"), (4.5, ":")):
                w = runs.KT / (factor * eta0 * a * radius ** 3 * 55 / 6)
                ax.semilogy(lag[sel], a * np.exp(-w * lag[sel]), style, color="tab:red",
                            label=r"$\eta_{eff}$ = %g $\eta_0$ (Milner-Safran)" % factor)
    ax.set_xlabel("lag (ps)")
    ax.set_ylabel(r"$\langle u_{2m}(0) u_{2m}(t)\rangle$")
    ax.legend(fontsize=7)
    ax.set_title("quasi-sphere V* = %.2f at rest in the solvent" % QUASI_SPHERE, fontsize=8)
    paper.save_figure(fig, png)


def plot_spectrum(rows, png):
    plt = paper.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    l = np.arange(2, SPECTRUM_LMAX + 1)
    for r in rows:
        p = np.array([float(r["power_l%d" % li]) for li in l])
        e = np.array([float(r["power_error_l%d" % li]) for li in l])
        ax.errorbar(l, p, e, fmt="o", ms=3, capsize=2, label="seed %s: $\\kappa_{eff}$ = %s $\\pm$ %s kT" % (
            r["seed"], r["kappa_eff_over_kT"], r["kappa_error"]))
        k, sg, c = float(r["kappa_eff_over_kT"]), float(r["tension_reduced"]), float(r["noise_floor"])
        ll = np.linspace(2, SPECTRUM_LMAX, 50)
        ax.plot(ll, 1 / (k * (ll - 1) * (ll + 2) * (ll * (ll + 1) + sg)) + c, "-", lw=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("l")
    ax.set_ylabel(r"$\langle |u_{lm}|^2 \rangle$")
    ax.legend(fontsize=7)
    ax.set_title(r"static spectrum, nominal $\kappa$ = 20 kT", fontsize=8)
    paper.save_figure(fig, png)


FREE_ENERGY_ALPHAS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7)
FREE_ENERGY_STIFFNESS = 20000.0   # kT, item 7's window spring
FREE_ENERGY_KAPPA = 20.0          # kT, the membrane's bending rigidity (paper.equilibrium_task)


def free_energy_points(alphas, seeds, steps, ramp=0, shapes=("discocyte", "prolate"), vertices=500):
    """The umbrella windows: each alpha0 from each starting shape, seeds outermost; with ramp > 0 the umbrella's
    centre is moved to alpha0 over the first ramp steps, and with vertices other than 500 the vesicle is the
    finer mesh's (paper.equilibrium_task; each in its own folders)."""
    extra = {"ramp": int(ramp)} if ramp else {}
    if int(vertices) != 500:
        extra["vertices"] = int(vertices)
    return [dict({"start_shape": shape, "alpha0": float(a0), "stiffness": FREE_ENERGY_STIFFNESS, "steps": int(steps),
                  "sample_every": 100, "seed": int(s)}, **extra) for s in seeds for a0 in alphas for shape in shapes]


def window_vertices(row):
    """The number of vertices of an umbrella window's vesicle (500 where the row does not say)."""
    return int(row.get("vertices") or 500)


def mean_force(row):
    """(<alpha>, dF/dalpha / kappa, its error) of one umbrella window's row."""
    k, a = float(row["stiffness"]), float(row["alpha_mean"])
    return a, -k * (a - float(row["alpha0"])) / FREE_ENERGY_KAPPA, k * float(row["alpha_error"]) / FREE_ENERGY_KAPPA


def plot_free_energy(rows, png, short=None):
    """dF/dalpha / kappa against <alpha> for each window (colour: the starting shape, marker: the seed; dashed: a
    mesh of other than 500 vertices), and item 7's short windows (``short``: rows of results/free_energy.csv) for
    comparison."""
    plt = paper.pyplot()
    fig, ax = plt.subplots(figsize=(5.2, 3.8))
    markers = "osD^v"
    seeds = sorted({int(r["seed"]) for r in rows})
    meshes = sorted({window_vertices(r) for r in rows})
    for shape, colour in (("discocyte", "tab:blue"), ("prolate", "tab:red")):
        for k, seed in enumerate(seeds):
            for n in meshes:
                sel = sorted((mean_force(r) for r in rows if r["start_shape"] == shape and int(r["seed"]) == seed
                              and window_vertices(r) == n))
                if sel:
                    a, f, e = np.array(sel).T
                    ax.errorbar(a, f, e, fmt=markers[k % len(markers)] + ("-" if n == 500 else "--"), color=colour,
                                capsize=2, ms=4, label="from the %s, seed %d%s" % (
                                    shape, seed, "" if n == 500 else ", %d vertices" % n))
    if short:
        ax.plot([float(r["alpha"]) for r in short], [float(r["dF_dalpha_over_kappa"]) for r in short], "x:",
                color="grey", label="item 7 (windows 10 times shorter)")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel(r"$\langle\alpha\rangle$")
    ax.set_ylabel(r"$\kappa^{-1}\, dF/d\alpha$")
    ax.legend(fontsize=6)
    ax.set_title(r"V* = 0.59, $\kappa$ = 20 kT, %s vertices, windows of %s MD steps" % (
        ", ".join(str(n) for n in meshes), ", ".join(sorted({str(r["steps"]) for r in rows}))), fontsize=8)
    paper.save_figure(fig, png)


DRIVE_WINDOW = (0.1, 0.6)   # tau
DRIVE_ALPHA = 0.3           # the runs whose mean alpha over the window stays below this


def drive_rows():
    """One row per discocyte run at eta*_mb = ETA (item 2's, threshold's, orientation's): the slope of alpha(t) over
    DRIVE_WINDOW (per tau), X = gamma* <sin 2 theta> and the means of alpha and theta there."""
    import glob
    import re
    rows = []
    for name, setup in (("item2", "recorded"), ("causes_threshold", "recorded"), ("causes_orientation", "new")):
        # Every run folder, finished or not (the parameters from the sweep's folder name).
        for folder in sorted(glob.glob(os.path.join(paper.RUNS, name, "*", ""))):
            base = os.path.basename(os.path.dirname(folder))
            eta = re.search(r"eta_mb_star=([0-9.]+)", base)
            rate = re.search(r"shear_rate_star=([0-9.]+)", base)
            seed = re.search(r"seed=([0-9]+)", base)
            if not (eta and rate and seed) or float(eta.group(1)) != ETA or "start_shape=prolate" in base:
                continue
            point = {"shear_rate_star": float(rate.group(1)), "seed": int(seed.group(1))}
            trace = os.path.join(folder, "trace.csv")
            if not os.path.exists(trace):
                continue
            t, alpha, theta = paper.trace(trace)
            keep = (t >= DRIVE_WINDOW[0]) & (t <= DRIVE_WINDOW[1])
            if keep.sum() < 5:
                continue
            g = float(point["shear_rate_star"])
            rows.append({"runs": name, "setup": setup, "shear_rate_star": g, "seed": point["seed"],
                         "alpha_rate": round(float(np.polyfit(t[keep], alpha[keep], 1)[0]), 5),
                         "drive": round(float(g * np.mean(np.sin(2 * theta[keep]))), 5),
                         "alpha_mean": round(float(alpha[keep].mean()), 4),
                         "theta_mean": round(float(theta[keep].mean()), 4)})
    return rows


def drive_fit(rows):
    """(slope, its error, intercept, its error, number of runs) of alpha_rate = slope * drive + intercept over the
    rows with alpha_mean < DRIVE_ALPHA (least squares; errors from the residuals' scatter)."""
    use = [r for r in rows if r["alpha_mean"] < DRIVE_ALPHA]
    if len(use) < 3:
        return (float("nan"),) * 4 + (len(use),)
    x = np.array([r["drive"] for r in use])
    y = np.array([r["alpha_rate"] for r in use])
    design = np.vstack([x, np.ones_like(x)]).T
    coef = np.linalg.lstsq(design, y, rcond=None)[0]
    residual = y - design @ coef
    cov = residual @ residual / (len(y) - 2) * np.linalg.inv(design.T @ design)
    return float(coef[0]), float(math.sqrt(cov[0, 0])), float(coef[1]), float(math.sqrt(cov[1, 1])), len(use)


def plot_drive(rows, fits, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for (setup, label), colour in zip((("recorded", "axis along the vorticity (recorded)"),
                                        ("new", "axis along the gradient (new setup)")), ("C0", "C1")):
        sel = [r for r in rows if r["setup"] == setup]
        fitted = [r for r in sel if r["alpha_mean"] < DRIVE_ALPHA]
        ax.plot([r["drive"] for r in fitted], [r["alpha_rate"] for r in fitted], "o", color=colour, mfc="none"
                if setup == "new" else colour, label=label)
        left = [r for r in sel if r["alpha_mean"] >= DRIVE_ALPHA]
        if left:
            ax.plot([r["drive"] for r in left], [r["alpha_rate"] for r in left], "x", color=colour,
                    label="alpha above %g: not fitted" % DRIVE_ALPHA)
        slope, _, intercept, _, n = fits[setup]
        if n >= 3:
            x = np.linspace(0, max(r["drive"] for r in sel), 10)
            ax.plot(x, slope * x + intercept, "-", color=colour, lw=1)
    x = np.linspace(0, 1, 10)
    ax.plot(x, 0.12 * x, "k--", lw=0.8, label="paper's A / zeta_alpha = 0.12 (through 0)")
    ax.set_xlabel("gamma* <sin 2 theta> over tau %.1f-%.1f" % DRIVE_WINDOW)
    ax.set_ylabel("d alpha / dt (per tau)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


OSCILLATION_ETA = 3.0
OSCILLATION_RATES = (2.5, 3.0)


def shape_cycles(t, alpha, theta, high=0.6, low=0.4):
    """The motion of a run that may tumble and change shape: (the long axis's half turns, the number of times the
    shape went from a prolate (alpha above ``high``) back below ``low``, the time (tau) of each such return).
    Half turns count how far the unwrapped theta has turned from its start, in units of pi, rounded to the
    nearest (a long axis that passed the gradient direction once made one)."""
    u = np.unwrap(2 * np.asarray(theta)) / 2
    u += theta[0] - u[0]
    half_turns = int(math.floor(np.max(np.abs(u - u[0])) / math.pi + 0.5))
    returns, prolate = [], False
    for ti, ai in zip(t, alpha):
        if ai > high:
            prolate = True
        elif prolate and ai < low:
            returns.append(round(float(ti), 2))
            prolate = False
    return half_turns, len(returns), returns


def oscillation_task(point):
    """A shear run (``paper.shear_task``) that, if it has no checkpoint of its own, continues item 5's shorter run
    of the same point (``paper.continue_shorter`` from runs/item5_new, another sweep's folder); adds
    :func:`shape_cycles`."""
    paper.continue_shorter(point, files=("run.chk", "trace.csv"), source=os.path.join(paper.RUNS, "item5_new"))
    row = paper.shear_task(point)
    t, alpha, theta = paper.trace(os.path.join(point["directory"], "trace.csv"))
    half_turns, returns, when = shape_cycles(t, alpha, theta)
    row.update({"half_turns": half_turns, "returns_to_disc": returns, "return_times": " ".join(map(str, when))})
    return row


def sweep_rows(name, task, points, args, order=None):
    """The rows of sweep runs/<name> (with --plot-only those there, else the sweep of ``points`` run or resumed
    first), written to results/<name>.csv (sorted by ``order`` if given)."""
    rows = (paper.sweep.load_results(os.path.join(paper.RUNS, name)) if args.plot_only else
            paper.run_sweep(task, points, name, args.workers, args.scheduler))
    paper.write_csv(os.path.join(paper.RESULTS, name + ".csv"), sorted(rows, key=order) if order else rows,
                    list(rows[0]) if rows else [])
    return rows


def quasi_sphere_points(args):
    """The points of the quasi-sphere's runs (relaxation and spectrum): one per seed."""
    return [{"eta_mb_star": ETA, "seed": s, "length": args.length, "equilibrate": 100.0} for s in args.seeds]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("part", choices=("threshold", "orientation", "relaxation", "capillary", "spectrum",
                                         "figure2", "free_energy", "profile", "drive", "rest_shapes", "oscillation"))
    parser.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument("--rates", type=float, nargs="+", default=list(RATES))
    parser.add_argument("--taus", type=float, default=20.0, help="the longest run, in tau (threshold)")
    parser.add_argument("--length", type=float, default=1500.0, help="ps sampled after 100 ps (relaxation)")
    parser.add_argument("--alphas", type=float, nargs="+", default=list(FREE_ENERGY_ALPHAS),
                        help="umbrella centres (free_energy)")
    parser.add_argument("--steps", type=int, default=300000, help="MD steps per umbrella window (free_energy)")
    parser.add_argument("--ramp", type=int, default=0,
                        help="MD steps over which each window's umbrella moves from the starting shape to its centre "
                             "(free_energy; at most a fifth of --steps; 0: at once)")
    parser.add_argument("--shapes", nargs="+", choices=("discocyte", "prolate"), default=["discocyte", "prolate"],
                        help="the starting shapes of the windows (free_energy)")
    parser.add_argument("--vertices", type=int, default=500,
                        help="vertices of the vesicle (free_energy; prepared and cached in data/ if missing)")
    parser.add_argument("--from", dest="average_from", type=float, default=1.0,
                        help="tau from which the profile is averaged (profile)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scheduler", default=None)
    parser.add_argument("--plot-only", action="store_true")
    a = parser.parse_args()
    if a.part in ("threshold", "orientation"):
        name = "causes_" + a.part
        points = threshold_points(a.rates, a.seeds, a.taus)
        if a.part == "orientation":
            # runs.shear's setup (paper.SETUP: the discocyte's axis of symmetry along the gradient, 20 nm along
            # the vorticity), seeds outermost so that every rate has a first run before any has a second.
            points = [dict(p, **paper.SETUP) for s in a.seeds for p in points if p["seed"] == s]
        if a.plot_only:
            # Every finished run of the sweep besides the points asked for, so that a table rewritten with the
            # default --rates and --seeds keeps the runs made with others.
            keys = {paper.sweep.point_key(p) for p in points}
            for r in paper.sweep.load_results(os.path.join(paper.RUNS, name)):
                if r["point"] not in keys:
                    keys.add(r["point"])
                    points.append(json.loads(r["point"]))
            rows = rows_from_traces(name, points)
        else:
            paper.run_sweep(threshold_task, points, name, a.workers, a.scheduler)
            rows = rows_from_traces(name, points)
        table, crossing, error = paper.binomial_threshold([r for r in rows if r["finished"] or r["turned"]])
        paper.write_csv(os.path.join(paper.RESULTS, name + ".csv"),
                        sorted(rows, key=lambda r: (float(r["shear_rate_star"]), int(r["seed"]))), THRESHOLD_COLUMNS)
        plot(rows, table, crossing, error, os.path.join(paper.FIGURES, name + ".png"), name)
        for g, k, n, p, e in table:
            print("gamma* = %g: %d of %d turned prolate (%.2f +- %.2f)" % (g, k, n, p, e))
        print("threshold (half turned within the runs) gamma* = %.3g +- %.2g" % (crossing, error))
    elif a.part == "rest_shapes":
        points = [{"start_shape": "prolate", "alpha0": 0.0, "stiffness": 0.0, "steps": a.steps, "sample_every": 100,
                   "seed": 1, "vertices": n} for n in (1000, 2000)]
        rows = sweep_rows("causes_rest_shapes", paper.equilibrium_task, points, a,
                          order=lambda r: int(r["vertices"]))
        for r in rows:
            print("%s vertices, prolate at rest: alpha = %s +- %s (range %s-%s)" % (
                r["vertices"], r["alpha_mean"], r["alpha_error"], r["alpha_min"], r["alpha_max"]))
    elif a.part == "drive":
        rows = drive_rows()
        fits = {setup: drive_fit([r for r in rows if r["setup"] == setup]) for setup in ("recorded", "new")}
        paper.write_csv(os.path.join(paper.RESULTS, "causes_drive.csv"), rows, list(rows[0]) if rows else [])
        plot_drive(rows, fits, os.path.join(paper.FIGURES, "causes_drive.png"))
        for setup, (slope, se, intercept, ie, n) in fits.items():
            print("%s setup, %d runs with alpha < %g: A / zeta_alpha = %.3f +- %.3f per tau, -F'/zeta_alpha = "
                  "%.3f +- %.3f per tau" % (setup, n, DRIVE_ALPHA, slope, se, intercept, ie))
    elif a.part == "figure2":
        # Item 4's rates at eta*_mb = 1.62 from the prolate, in a box 1.5 times the default one in every direction
        # (the default box's runs are item 4's own): does the box decide whether the prolate turns into a lasting
        # tank-treading discocyte (1.84) and keeps tumbling (2.76)?
        name = "causes_figure2"
        points = [dict(paper.shear_point(1.62, g, "prolate", a.taus, s), box=list(LARGE_BOX)) for s in a.seeds
                  for g in (1.84, 2.76)]
        rows = sweep_rows(name, paper.shear_task, points, a)
        for r in rows:
            print(r["shear_rate_star"], r["seed"], r["motion"], r["final_shape"], r["settled"], r["taus_simulated"])
    elif a.part == "oscillation":
        rates = a.rates if a.rates != list(RATES) else list(OSCILLATION_RATES)
        seeds = a.seeds if a.seeds != list(SEEDS) else [3]
        taus = a.taus if a.taus != 20.0 else 40.0
        points = [paper.shear_point(OSCILLATION_ETA, g, "discocyte", taus, s, "new") for s in seeds for g in rates]
        rows = sweep_rows("causes_oscillation", oscillation_task, points, a,
                          order=lambda r: (float(r["shear_rate_star"]), int(r["seed"])))
        for r in rows:
            print("gamma* %s seed %s: %s, %s at the end (alpha %s), %s half turns, %s returns from the prolate "
                  "towards a discocyte (at %s tau), settled %s, %s tau" % (
                      r["shear_rate_star"], r["seed"], r["motion"], r["final_shape"], r["asphericity_mean"],
                      r["half_turns"], r["returns_to_disc"], r["return_times"] or "-", r["settled"],
                      r["taus_simulated"]))
    elif a.part == "free_energy":
        seeds = a.seeds if a.seeds != list(SEEDS) else [11, 12]
        rows = sweep_rows("causes_free_energy", paper.equilibrium_task,
                          free_energy_points(a.alphas, seeds, a.steps, a.ramp, a.shapes, a.vertices), a,
                          order=lambda r: (window_vertices(r), int(r["seed"]), r["start_shape"], float(r["alpha0"])))
        short_csv = os.path.join(paper.RESULTS, "free_energy.csv")
        short = None
        if os.path.exists(short_csv):
            import csv
            with open(short_csv) as f:
                short = list(csv.DictReader(f))
        if rows:
            plot_free_energy(rows, os.path.join(paper.FIGURES, "causes_free_energy.png"), short)
        for r in rows:
            a_mean, f, e = mean_force(r)
            print("%d vertices, seed %s from the %s, alpha0 %s: <alpha> = %.4f, dF/dalpha = %.2f +- %.2f kappa" % (
                window_vertices(r), r["seed"], r["start_shape"], r["alpha0"], a_mean, f, e))
    elif a.part == "profile":
        rates = a.rates if a.rates != list(RATES) else [1.0]
        seeds = a.seeds if a.seeds != list(SEEDS) else [11]
        taus = a.taus if a.taus != 20.0 else 3.0
        points = [{"shear_rate_star": g, "seed": s, "taus": taus, "average_from": a.average_from}
                  for g in rates for s in seeds]
        rows = sweep_rows("causes_profile", profile_task, points, a)
        for r in rows:
            print("gamma* %s seed %s: the shear rate near the vesicle's plane %s +- %s of the imposed, elsewhere %s +- %s"
                  % (r["shear_rate_star"], r["seed"], r["centre_rate_ratio"], r["centre_error"],
                     r["outer_rate_ratio"], r["outer_error"]))
    elif a.part == "spectrum":
        rows = sweep_rows("causes_spectrum", spectrum_task, quasi_sphere_points(a), a)
        if rows:
            plot_spectrum(rows, os.path.join(paper.FIGURES, "causes_spectrum.png"))
        for r in rows:
            print("seed %s: kappa_eff = %s +- %s kT, tension %s +- %s" % (r["seed"], r["kappa_eff_over_kT"],
                                                                       r["kappa_error"], r["tension_reduced"],
                                                                       r["tension_error"]))
    elif a.part == "capillary":
        points = [{"vm_tau_over_rcap": v, "seed": s, "taus": 3.0, "average_from": 1.0} for v in (0.5, 1.0, 1.5, 2.0)
                  for s in a.seeds]
        rows = sweep_rows("causes_capillary", capillary_flow_task, points, a,
                          order=lambda r: float(r["vm_tau_over_rcap"]))
        for r in rows:
            print("label %s: v_m with the vesicle %s +- %s R_cap/tau, vesicle %s" % (
                r["vm_tau_over_rcap"], r["vm_measured"], r["vm_error"], r["vesicle_velocity"]))
    else:
        name = "causes_relaxation"
        rows = sweep_rows(name, relaxation_task, quasi_sphere_points(a), a)
        if rows:
            plot_relaxation([paper.point_folder(os.path.join(paper.RUNS, name), r) for r in rows],
                            os.path.join(paper.FIGURES, "causes_relaxation.png"))
        for r in rows:
            print(r)


if __name__ == "__main__":
    main()
