"""Shared parts of the scripts that reproduce Noguchi & Gompper, J. Phys.: Condens. Matter 17, S3439 (2005)
(docs/model.md section 7): the prepared vesicles, the sweep tasks (one simulation per point, resumable from its own
checkpoint) and the writers of ``results/*.csv``.

Each ``examples/paper/item*.py`` script runs its points through ``openmmvesicle.sweep`` into
``examples/paper/runs/<item>/`` (one folder per point: the reporter's CSV, the checkpoint; ``results.csv``), so a
sweep that is stopped resumes where it was; ``--plot-only`` redraws the figures and tables from what is there.
"""
import csv
import json
import math
import os
import sys
import time

import numpy as np

from openmmvesicle import analysis, io, reporters, runs, sweep

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
RESULTS = os.path.join(ROOT, "results")
RUNS = os.path.join(HERE, "runs")
FIGURES = os.path.join(HERE, "figures")


def vesicle(shape, vertices=500):
    """The prepared V* = 0.59 vesicle of ``shape`` ("discocyte" or "prolate") with ``vertices`` vertices (mean bond
    1 nm): an npz in ``data/`` (made by ``builders.deflate`` through ``runs.prepared_vesicle`` if it is missing;
    the 500-vertex ones are committed)."""
    name = "vesicle_%s.npz" % shape if vertices == 500 else "vesicle_%s_%d.npz" % (shape, vertices)
    path = os.path.join(HERE, "data", name)
    if not os.path.exists(path):
        runs.prepared_vesicle(vertices, shape, path=path)
    return path


def trace(csv_path):
    """(t/tau, alpha, theta) arrays of membrane 0 of a VesicleReporter CSV."""
    rows = [r for r in reporters.read_rows(csv_path) if r["membrane"] == "0"]
    t = np.array([float(r["t_over_tau"]) for r in rows])
    alpha = np.array([float(r["asphericity"]) for r in rows])
    theta = np.array([float(r["inclination"]) for r in rows])
    return t, alpha, theta


def prolate_onset(t, alpha, level=0.5, hold=1.0):
    """The first time (tau) from which alpha stays above ``level`` for at least ``hold`` tau, or nan."""
    above = alpha > level
    for i in np.flatnonzero(above):
        j = np.searchsorted(t, t[i] + hold)
        if j <= len(t) and j > i and np.all(above[i:j]) and t[min(j, len(t)) - 1] >= t[i] + hold - 0.06:
            return float(t[i])
    return float("nan")


def describe(t, alpha, theta, tail=1 / 3):
    """The row of a shear run from its trace: motion and final shape over the last ``tail`` of the run (at least
    2 tau; a run that tumbled and tank-treads at the end is "tank-treading"), whether it tumbled at any time
    ("tumbled", 0 or 1), means and standard errors of alpha and theta there (the standard error from 4
    blocks)."""
    keep = t >= t[-1] - max(tail * t[-1], min(2.0, t[-1]))
    tt, aa, th = t[keep], alpha[keep], theta[keep]
    # Tumbling over the whole run counts (a half turn may take longer than the tail); else the tail decides.
    whole = analysis.classify_motion(t, theta) if len(t) >= 3 else "undetermined"
    motion = whole
    if motion != "tumbling":
        motion = analysis.classify_motion(tt, th) if len(tt) >= 3 else "undetermined"
    # Whether the long axis passed through the gradient direction at some time (|theta| unwrapped from its start
    # reached pi/2).
    passed = False
    if len(t) >= 3:
        u = np.unwrap(2 * theta) / 2
        u += theta[0] - u[0]
        passed = bool(np.max(np.abs(u)) >= np.pi / 2)
    if motion == "undetermined" and len(t) >= 3:
        # What classify_motion leaves open, as the paper counts it: a long axis that passed through the gradient
        # direction tumbled, even if the turn ended as a tank-treading discocyte at a new angle (fig. 2a); one
        # that stayed inside (-pi/2, pi/2) tank-treads, its mean angle drifting while the shape changes
        # ("theta_drift", the drift over the tail).
        motion = "tumbling" if passed else "tank-treading"
    if motion == "tumbling" and len(tt) >= 3 and analysis.classify_motion(tt, th) == "tank-treading":
        motion = "tank-treading"      # tumbled first, tank-treads at the end (fig. 2a)
    blocks = [b for b in np.array_split(np.arange(len(tt)), 4) if len(b)]

    def mean_error(x):
        means = np.array([x[b].mean() for b in blocks])
        return float(x.mean()), float(means.std(ddof=1) / np.sqrt(len(means))) if len(means) > 1 else float("nan")

    am, ae = mean_error(aa)
    tm, te = mean_error(th)
    # Settled: alpha over the last quarter (at least 2 tau) drifts by less than its noise; otherwise the last state
    # is a transient, reported as "not settled", never as a final state.
    if len(t) >= 8:
        ok, adrift, anoise = analysis.settled(t, alpha, fraction=0.25, minimum=min(2.0, t[-1] - t[0]))
    else:
        ok, adrift, anoise = False, float("nan"), float("nan")
    drift = float(np.polyfit(tt, np.unwrap(2 * th) / 2, 1)[0] * (tt[-1] - tt[0])) if len(tt) >= 3 else float("nan")
    return {"motion": motion, "tumbled": int(whole == "tumbling" or passed),
            "final_shape": analysis.classify_shape(aa), "asphericity_mean": round(am, 4),
            "theta_drift": round(drift, 3),
            "asphericity_error": round(ae, 4), "inclination_mean": round(tm, 4), "inclination_error": round(te, 4),
            "settled": int(ok), "alpha_drift": round(adrift, 4), "alpha_noise": round(anoise, 4),
            "taus_simulated": round(float(t[-1]), 3)}


SHEAR_BOX = (36, 16, 24)   # nm: the box of the shear runs recorded so far (items 2-5)
# The setup of the shear runs from now on (runs.shear's defaults): the discocyte's axis of symmetry along the
# gradient in a box 20 nm wide along the vorticity. Their points carry both, so that they never mix with the rows
# recorded with the axis along the vorticity in the 16 nm box.
SETUP = {"symmetry_axis": "gradient", "box": [36, 20, 24]}
# Shear runs whose vesicle outgrew the default box, (eta*_mb, gamma*, start shape, seed) -> the box they run in.
# MPCDIntegrator keeps every membrane 1 nm from its periodic images, so a discocyte 14.0 nm across along the
# vorticity (y) does not fit 16 nm: item 5's prolate at eta*_mb = 3, gamma* = 1.5 (after 5.2 tau) and item 4's
# prolate at 1.62, 1.84 with seed 4 (at 20.4 tau, turning through a discocyte a second time).
WIDER = {(3.0, 1.5, "prolate", 3): [36, 20, 24], (1.62, 1.84, "prolate", 4): [36, 20, 24]}


def seconds_per_tau(start, steps, run):
    """Wall seconds since ``start`` (time.time()) per tau simulated now: ``steps`` MD steps of ``run`` (what
    Run.advance returned, or a sum of them: a resumed run counts only its new part); NaN if it simulated
    nothing."""
    taus = steps * runs.DT / run.tau if run is not None else 0.0
    return round((time.time() - start) / taus, 1) if taus > 0 else float("nan")


def shear_point(eta_mb_star, shear_rate_star, start_shape, taus, seed, setup="recorded"):
    """The sweep point of a shear run: with setup "new", runs.shear's defaults (SETUP: the discocyte's axis of
    symmetry along the gradient, 20 nm along the vorticity); with "recorded", the setup of the rows recorded so
    far (the axis along the vorticity, the 16 nm box, or the box of WIDER)."""
    point = {"eta_mb_star": eta_mb_star, "shear_rate_star": shear_rate_star, "start_shape": start_shape,
             "taus": taus, "seed": seed}
    if setup == "new":
        point.update(SETUP)
        return point
    box = WIDER.get((eta_mb_star, shear_rate_star, start_shape, seed))
    if box is not None:
        point["box"] = box
    return point


# What MPCDIntegrator says when a membrane no longer fits the box, and what a stopped run's row says of it.
BOX_FAILURES = (("reaches the Lees-Edwards boundary", "the membrane reached the Lees-Edwards boundary"),
                ("too much for the periodic box", "the membrane outgrew the periodic box"))


def shear_task(point):
    """One shear run (a sweep task): point = {eta_mb_star, shear_rate_star, start_shape, taus, seed} (+ the
    sweep's "directory"; optionally "box", the box in nm, default SHEAR_BOX); resumes from the checkpoint in its
    directory, or with none there continues the sweep's shorter run of the same point (:func:`continue_shorter`: a
    sweep run again with a longer taus extends its runs); returns :func:`describe`'s row plus the
    wall time per tau and the calibrated flip rate. A run whose membrane no longer fits the box (BOX_FAILURES: it
    reaches the Lees-Edwards boundary, or outgrows the periodic box) ends there: its row (the trace so far) then
    has "stopped" saying which and settled = 0."""
    d = point["directory"]
    start = time.time()
    continue_shorter(point, files=("run.chk", "trace.csv"))
    # One thread per run (sweeps run several side by side); PAPER_THREADS=2 for a run alone on the machine (the
    # trajectory is the same on any number of threads).
    run = runs.shear(point["shear_rate_star"], taus=point["taus"], eta_mb_star=point["eta_mb_star"],
                     vesicle=vesicle(point["start_shape"]), output=os.path.join(d, "trace"),
                     threads=int(os.environ.get("PAPER_THREADS", "1")),
                     seed=point["seed"], checkpoint=os.path.join(d, "run.chk"), box=tuple(point.get("box", SHEAR_BOX)),
                     symmetry_axis=point.get("symmetry_axis", "vorticity"))
    done_before = os.path.exists(run.checkpoint)
    stopped = ""
    try:
        steps = run.advance()
    except Exception as e:
        # The box is too small for the shape the vesicle took: a vesicle that drifts along the gradient while it
        # turns reaches the Lees-Edwards boundary, or a discocyte grows wider along the vorticity than the box
        # allows. The integrator refuses to go on, as it must; the run ends there, and its row is that of the
        # trace so far, marked as stopped and not settled. Anything else is an error.
        stopped = next((why for text, why in BOX_FAILURES if text in str(e)), "")
        if not stopped:
            raise
        steps = 0
    row = describe(*trace(run.csv))
    row.update({"flip_rate_per_ps": round(run.parameters["flip_rate"], 5), "R0": round(run.parameters["R0"], 4),
                "seconds_per_tau": seconds_per_tau(start, steps, run), "resumed": int(done_before)})
    if stopped:
        row.update({"stopped": stopped, "settled": 0})
    return row


def point_folder(directory, row):
    """The folder of a sweep row's point (from its "point" column, the sweep's key)."""
    return os.path.join(directory, sweep._folder(json.loads(row["point"])))


def run_sweep(task, points, name, workers, scheduler=None):
    """``sweep.run`` into ``runs/<name>``, the examples folder on the workers' path (for Dask's)."""
    os.environ["PYTHONPATH"] = HERE + os.pathsep + os.environ.get("PYTHONPATH", "")
    return sweep.run(task, points, os.path.join(RUNS, name), workers=workers, scheduler=scheduler)


def bracket(kept, turned):
    """A transition between parameter values: the midpoint between the largest value that kept the old state and
    the smallest that reached the new one, and half their distance; (nan, nan) if some kept value is not below
    every turned one (runs of several seeds with both outcomes at one value: see :func:`binomial_threshold`) or
    either list is empty."""
    if not kept or not turned or max(kept) >= min(turned):
        return float("nan"), float("nan")
    return 0.5 * (max(kept) + min(turned)), 0.5 * (min(turned) - max(kept))


def binomial_threshold(rows, key="shear_rate_star"):
    """Per value of ``key`` (the shear rate, or v_m tau / R_cap): (value, runs that turned, runs, fraction, its
    binomial standard error), from each row's ``turned`` (0 or 1); and the value at which the fraction crosses
    1/2 (linear between neighbouring values) with the half-distance of the bracketing values as its error."""
    by = {}
    for r in rows:
        by.setdefault(float(r[key]), []).append(int(r["turned"]))
    table = []
    for g in sorted(by):
        k, n = sum(by[g]), len(by[g])
        p = k / n
        # The Agresti-Coull standard error (the fraction's error with two runs of each outcome added), so that
        # 0 of 3 and 3 of 3 carry an error too.
        q = (k + 2.0) / (n + 4.0)
        err = math.sqrt(q * (1 - q) / (n + 4.0))
        table.append((g, k, n, p, err))
    crossing, error = float("nan"), float("nan")
    for (g0, _, _, p0, _), (g1, _, _, p1, _) in zip(table, table[1:]):
        if p0 < 0.5 <= p1:
            crossing = g0 + (0.5 - p0) * (g1 - g0) / (p1 - p0)
            error = 0.5 * (g1 - g0)
            break
    return table, crossing, error


def described_rows(directory, keep=None):
    """The rows of a sweep of shear runs (``directory``/results.csv; with ``keep``, those for which keep(row) is
    true), each described again from its trace (:func:`describe`), so that the tables follow the present
    classification; a stopped run stays not settled."""
    rows = [r for r in sweep.load_results(directory) if keep is None or keep(r)]
    for r in rows:
        r.update(describe(*trace(os.path.join(point_folder(directory, r), "trace.csv"))))
        if r.get("stopped"):
            r["settled"] = 0    # it ended early (shear_task): not a final state
    return rows


def longest(rows):
    """Per run (eta*_mb, gamma*, start shape, seed, box), only the row of its longest simulation (taus_simulated,
    else taus): a run continued to a longer taus is one run, not two. In the order first seen."""
    best = {}
    length = lambda r: float(r.get("taus_simulated") or r["taus"])
    for r in rows:
        key = (float(r["eta_mb_star"]), float(r["shear_rate_star"]), r["start_shape"], int(r["seed"]), r.get("box"))
        if key not in best or length(r) > length(best[key]):
            best[key] = r
    return list(best.values())


def rows_of(task, points, name, args):
    """The rows of sweep ``name``: with ``--plot-only`` those already in runs/<name>/results.csv, else the sweep
    of ``points`` run (resumed) first; SystemExit if there are none."""
    name += suffix(args)
    if args.plot_only:
        rows = (described_rows(os.path.join(RUNS, name)) if task is shear_task
                else sweep.load_results(os.path.join(RUNS, name)))
    else:
        rows = run_sweep(task, points, name, args.workers, args.scheduler)
    if not rows:
        raise SystemExit("%s: no finished runs in %s" % (name, os.path.join(RUNS, name)))
    return rows


def pyplot():
    """matplotlib.pyplot with the Agg backend (PNG files, no display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save_figure(fig, png):
    """Lay out, save (110 dpi, the folder made) and close a figure."""
    fig.tight_layout()
    os.makedirs(os.path.dirname(png), exist_ok=True)
    fig.savefig(png, dpi=110)
    pyplot().close(fig)


def write_csv(path, rows, columns):
    """``rows`` (dicts) to ``path`` with ``columns`` (in that order), sorted as given."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)


SHEAR_COLUMNS = ["eta_mb_star", "shear_rate_star", "start_shape", "motion", "tumbled", "final_shape", "settled",
                 "asphericity_mean", "asphericity_error", "alpha_drift", "alpha_noise", "inclination_mean",
                 "inclination_error", "theta_drift", "taus", "seed", "item", "stopped"]


def suffix(args):
    """"_new" for the runs of the new setup (``--setup new``, the default; see SETUP), "" for the recorded ones: the
    sweep folders, tables and figures of the two setups never mix."""
    return "_new" if getattr(args, "setup", "recorded") == "new" else ""


def result_path(name, args):
    """results/<name> of the setup of ``args`` (see :func:`suffix`)."""
    base, ext = os.path.splitext(name)
    return os.path.join(RESULTS, base + suffix(args) + ext)


def figure_path(name, args):
    """figures/<name> of the setup of ``args`` (see :func:`suffix`)."""
    base, ext = os.path.splitext(name)
    return os.path.join(FIGURES, base + suffix(args) + ext)


def update_shear_phases(rows, item, args=None):
    """Merge a sweep's rows into ``results/shear_phases.csv`` (``shear_phases_new.csv`` for the new setup; one row
    per run, its longest simulation: a run already there, same eta*_mb, gamma*, start shape and seed, is replaced
    by a row as long or longer)."""
    path = result_path("shear_phases.csv", args)
    old = []
    if os.path.exists(path):
        with open(path, newline="") as f:
            old = list(csv.DictReader(f))
    key = lambda r: (float(r["eta_mb_star"]), float(r["shear_rate_star"]), r["start_shape"], int(r["seed"]))
    merged = {key(r): r for r in old}
    for r in longest(rows):
        r = dict(r, item=item, taus=r.get("taus_simulated") or r["taus"])   # the simulated length
        if key(r) not in merged or float(r["taus"]) >= float(merged[key(r)]["taus"]):
            merged[key(r)] = r  # (a run continued to a longer taus replaces its shorter row, not the reverse)
    write_csv(path, [merged[k] for k in sorted(merged)], SHEAR_COLUMNS)
    return path


def common_arguments(parser, workers=2, taus=None, seed=3, setup=True):
    """The options every item script has: --workers, --scheduler, --plot-only, --seed, (with ``taus``, the
    default run length in tau) --taus and (with ``setup``, for the shear runs, whose orientation and box SETUP
    changes) --setup."""
    parser.add_argument("--workers", type=int, default=workers, help="runs at a time (one thread each)")
    parser.add_argument("--seed", type=int, default=seed)
    if taus is not None:
        parser.add_argument("--taus", type=float, default=taus, help="run length in tau (default %g)" % taus)
    parser.add_argument("--scheduler", default=None, help='a Dask scheduler address, or "local"')
    parser.add_argument("--plot-only", action="store_true", help="no new runs: tables and figures from what exists")
    if not setup:
        return parser
    parser.add_argument("--setup", choices=("new", "recorded"), default="new",
                        help="new (default): runs.shear's setup (the discocyte's axis of symmetry along the gradient, "
                             "20 nm along the vorticity), its own folders, tables (*_new.csv) and figures "
                             "(*_new.png); recorded: the setup of the committed runs (the axis along the vorticity, "
                             "16 nm), to redraw their tables and figures")
    return parser


EQUILIBRIUM_STEP = 0.005       # ps, the paper's MD step (h / 20)
FRICTION = 1.0                 # 1/ps: the Langevin friction standing in for the solvent at rest


def equilibrium_task(point):
    """One equilibrium run of the membrane alone (a sweep task), in the paper's model (kappa = 20 kT, V* = 0.59,
    flips at 30 attempts per bond per ps) under a Langevin friction instead of the solvent: at rest the solvent
    changes the dynamics, not the Boltzmann distribution of shapes, which is what items 1 and 7 measure.

    point = {start_shape, alpha0, stiffness, steps, sample_every, seed} (and optionally vertices, default 500:
    :func:`vesicle`'s; ramp, default 0): with stiffness > 0 an umbrella
    (stiffness / 2)(alpha - alpha0)^2 (``builders.asphericity_restraint``) holds the asphericity near alpha0.
    With ramp > 0 the umbrella's centre moves from the starting shape's asphericity to alpha0 over the first
    ramp steps (at most the discarded fifth), so that a window far from its starting shape pulls it there
    gradually instead of all at once. The first fifth of the steps is discarded; the samples of alpha (and of the
    bending energy) are saved to ``samples.npz`` in the point's directory, which a re-run resumes from (whole
    chunks of 10,000 steps)."""
    import math

    import openmm
    from openmmvesicle import MPCDIntegrator, builders, mesh

    d = point["directory"]
    out = os.path.join(d, "samples.npz")
    x, t, _ = io.load_vesicle(vesicle(point["start_shape"], int(point.get("vertices", 500))))
    size = float(math.ceil(2 * np.ptp(x, axis=0).max() + 4))
    system, x, force = builders.vesicle_system(x, t, (size, size, size), reduced_volume=0.59,
                                               flips=(30 * 20 * EQUILIBRIUM_STEP, 20))
    force.setBondFlipSeed(int(point["seed"]))
    centre = x.mean(axis=0)
    umbrella = builders.asphericity_restraint(range(len(x)), point["alpha0"], point["stiffness"], centre=centre)
    system.addForce(umbrella)
    # The vesicle's centre of mass is held (a stiff spring on it) so that it never meets the periodic box.
    hold = openmm.CustomCentroidBondForce(1, "0.5*1000*((x1-%r)^2+(y1-%r)^2+(z1-%r)^2)" % tuple(centre))
    hold.addGroup(list(range(len(x))))
    hold.addBond([0], [])
    system.addForce(hold)
    integrator = MPCDIntegrator(1.0, 10 * EQUILIBRIUM_STEP, math.pi / 2, EQUILIBRIUM_STEP)
    integrator.setSolventDensity(0)
    integrator.setFriction(FRICTION)
    integrator.setRandomNumberSeed(int(point["seed"]))
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("CPU"), {"Threads": "1"})
    every, total, burn = int(point["sample_every"]), int(point["steps"]), int(point["steps"]) // 5
    ramp, target = int(point.get("ramp", 0)), float(point["alpha0"])
    if not 0 <= ramp <= burn:
        raise ValueError("equilibrium_task: ramp must be 0 to the discarded %d steps, got %d" % (burn, ramp))
    alpha_start = float(analysis.asphericity(x))
    alphas, bending, step = [], [], 0
    if os.path.exists(out):
        old = np.load(out, allow_pickle=False)
        alphas, bending, step = list(old["alpha"]), list(old["bending"]), int(old["step"])
        alpha_start = float(old["alpha_start"]) if "alpha_start" in old.files else alpha_start
        with open(os.path.join(d, "state.xml")) as f:
            context.setState(openmm.XmlSerializer.deserialize(f.read()))
        force.setTrianglesInContext(context, [int(v) for v in old["triangles"]])
    else:
        context.setPositions(x)
        context.setVelocitiesToTemperature(1.0 / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
            openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), int(point["seed"]))
    start = time.time()
    while step < total:
        for _ in range(10000 // every):
            if step < ramp:
                context.setParameter("alpha0", alpha_start + (target - alpha_start) * min(1.0, (step + every) / ramp))
            integrator.step(every)
            step += every
            if step > burn:
                alphas.append(builders.asphericity_from_sums(umbrella.getCollectiveVariableValues(context), len(x)))
                bending.append(force.getMeasurements(context).bendingEnergy)
        state = context.getState(getPositions=True, getVelocities=True, getParameters=True)
        with open(os.path.join(d, "state.xml"), "w") as f:
            f.write(openmm.XmlSerializer.serialize(state))
        np.savez(out + ".tmp.npz", alpha=np.array(alphas), bending=np.array(bending), step=step,
                 alpha_start=alpha_start, triangles=np.array(force.getTrianglesInContext(context)))
        os.replace(out + ".tmp.npz", out)
    a = np.array(alphas)
    blocks = np.array([b.mean() for b in np.array_split(a, 10)])
    return {"alpha_mean": round(float(a.mean()), 5), "alpha_error": round(float(blocks.std(ddof=1) / np.sqrt(10)), 5),
            "alpha_min": round(float(a.min()), 4), "alpha_max": round(float(a.max()), 4),
            "bending_over_8pi_kappa": round(float(np.mean(bending)) / (8 * math.pi * 20.0), 4),
            "samples": len(a), "seconds": round(time.time() - start, 1)}


class AxisReporter:
    """Every ``interval`` steps one row per report to a CSV: t/tau, asphericity, the distance of the centroid
    from the capillary's axis (the z line through the box centre, nm), and |e1 . z|, |e3 . z| (the longest and
    the shortest principal axis against the flow), for :func:`classify_capillary`. Appends when resuming."""

    def __init__(self, path, interval, tau, centre, append=False):
        self._path, self._interval, self._tau, self._centre = path, int(interval), tau, np.asarray(centre)
        if not append or not os.path.exists(path):
            with open(path, "w") as f:
                f.write("step,t_over_tau,asphericity,off_axis,long_axis_z,short_axis_z\n")

    def describeNextReport(self, simulation):
        steps = self._interval - simulation.currentStep % self._interval
        return (steps, True, False, False, False, None)

    def report(self, simulation, state):
        import openmm
        x = state.getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        values, axes = analysis.principal_axes(x)
        c = x.mean(axis=0)
        off = float(np.hypot(c[0] - self._centre[0], c[1] - self._centre[1]))
        t = state.getTime().value_in_unit(openmm.unit.picosecond) / self._tau
        with open(self._path, "a") as f:
            f.write("%d,%.5g,%.5f,%.4f,%.4f,%.4f\n" % (simulation.currentStep, t, analysis.asphericity(x), off,
                                                       abs(axes[0][2]), abs(axes[2][2])))


def classify_capillary(alpha, long_z, short_z, off_axis, radius):
    """The shape of a vesicle in a capillary over a stretch of a run (arrays): 'prolate' (alpha > 0.5 on average,
    long axis along the flow, |e1 . z| > 0.8), 'parachute' (the shortest axis along the flow, |e3 . z| > 0.8, and
    the centre within 0.1 R_cap of the axis: coaxial), else 'discocyte'; and the mean distance off the axis in
    units of R_cap."""
    off = float(np.mean(off_axis)) / radius
    if np.mean(alpha) > 0.5 and np.mean(long_z) > 0.8:
        return "prolate", off
    if np.mean(short_z) > 0.8 and off < 0.1:
        return "parachute", off
    return "discocyte", off


def continue_shorter(point, files=("run.chk", "trace.csv", "axes.csv"), source=None):
    """Let a longer run of a point continue a shorter one: if the point's folder has no checkpoint yet and the
    same point with a smaller ``taus`` has finished in a sibling folder (or, with ``source``, in that sweep's
    folder: another script's runs), its checkpoint and traces are copied (the longest such run), so that the run
    resumes from where that one ended. Returns the taus continued (0 if none)."""
    import shutil
    d = point["directory"]
    if os.path.exists(os.path.join(d, files[0])):
        return 0.0
    parent = source or os.path.dirname(d)
    own = {k: v for k, v in point.items() if k not in ("directory", "taus")}
    best, best_taus = None, 0.0
    for row in sweep.load_results(parent):
        other = json.loads(row["point"])
        taus = float(other.get("taus", 0))
        if {k: v for k, v in other.items() if k != "taus"} == own and best_taus < taus < float(point["taus"]):
            folder = os.path.join(parent, sweep._folder(other))
            if os.path.exists(os.path.join(folder, files[0])):
                best, best_taus = folder, taus
    if best is None:
        return 0.0
    for name in files:
        if os.path.exists(os.path.join(best, name)):
            shutil.copyfile(os.path.join(best, name), os.path.join(d, name))
    return best_taus


def capillary_task(point):
    """One capillary run (a sweep task): point = {vesicle ("fluid" or "rbc"), vm_tau_over_rcap, eta_mb_star,
    radius, taus, seed}; a V* = 0.59 discocyte starts on the axis (``runs.capillary``); resumes from its
    checkpoint. Returns the final shape and distance off the axis over the last third, the mean asphericity and
    the wall time per tau."""
    d = point["directory"]
    start = time.time()
    continued = continue_shorter(point)
    run = runs.capillary(point["vm_tau_over_rcap"], taus=point["taus"], radius=point["radius"],
                         eta_mb_star=point["eta_mb_star"], rbc=point["vesicle"] == "rbc",
                         vesicle=vesicle("discocyte"), output=os.path.join(d, "trace"), threads=1,
                         seed=point["seed"], checkpoint=os.path.join(d, "run.chk"))
    resumed = os.path.exists(run.checkpoint)
    box = run.system.getDefaultPeriodicBoxVectors()
    import openmm
    centre = [box[0][0].value_in_unit(openmm.unit.nanometer) / 2, box[1][1].value_in_unit(openmm.unit.nanometer) / 2]
    every = max(1, int(round(0.05 * run.tau / runs.DT)))
    axes_csv = os.path.join(d, "axes.csv")
    run.reporters.append(AxisReporter(axes_csv, every, run.tau, centre, append=resumed))
    steps = run.advance()
    rows = reporters.read_rows(axes_csv)
    t = np.array([float(r["t_over_tau"]) for r in rows])
    keep = t >= t[-1] * 2 / 3
    col = lambda name: np.array([float(r[name]) for r in rows])[keep]
    shape, off = classify_capillary(col("asphericity"), col("long_axis_z"), col("short_axis_z"), col("off_axis"),
                                    point["radius"])
    return {"final_shape": shape, "off_axis": round(off, 3), "asphericity_mean": round(float(col("asphericity").mean()), 4),
            "long_axis_z": round(float(col("long_axis_z").mean()), 3),
            "short_axis_z": round(float(col("short_axis_z").mean()), 3), "taus_simulated": round(float(t[-1]), 3),
            "seconds_per_tau": seconds_per_tau(start, steps, run), "resumed": int(resumed),
            "continued_from_taus": continued}
