#!/usr/bin/env python3
"""A fluid vesicle in shear at a viscosity contrast lambda = eta_in / eta_out: its tank-treading angle theta(lambda)
and the turn to tumbling or swinging above a lambda_c, beside Keller and Skalak's theory of a fixed-shape
ellipsoid for the axes the vesicle has, under an angular-momentum-conserving collision rule and under plain SRD.

The vesicle: 500 vertices at V* = 0.85 (a prolate, made once by ``runs.prepared_vesicle`` into
``data/vesicle_prolate_v085.npz``), the membrane viscosity at the floor of the calibration (``runs.shear``'s
default flip rate), the inside solvent's mass set for lambda under the run's collision rule
(``runs.shear(viscosity_ratio=..., collision=...)``; tau and gamma* those of the outside fluid under that rule).
``--collision`` (default MPC-AT+a: fluids of different viscosity need the angular-momentum correction, docs/model.md
section 3; "SRD" for the comparison) and gamma* = ``--rate`` (default 1). MPC-AT+a's eta0 is 0.46 times SRD's, so
tau is too: gamma* = 1 under MPC-AT+a is about the shear rate (1/ps) of gamma* = 2.2 under SRD, and a run of 20
tau is a strain of 20, more than one tumbling period 2 pi (r + 1/r) / gamma-dot (about 15 strain units for this
vesicle's axis ratio r = 1.9); Keller and Skalak's lambda_c does not depend on the rate. Each run is a sweep
point (``openmmvesicle.sweep``) under ``runs/contrast/``, run in pieces of 2 tau (``causes.advance_in_pieces``)
up to ``--taus`` from its checkpoint, so that a killed run loses little and resumes.

Each row: the motion over the run and its last half (``paper.describe``: tumbling once the long axis passed the
gradient direction), theta and alpha over the last half (errors from 4 blocks), whether alpha settled, the
standard deviation of theta over the last half (swinging: theta and the shape oscillate while the membrane
tank-treads), the membrane's mean rotation rate about the vorticity over the last half (in 1/tau), and the
ellipsoid axes a1 >= a2 (shear plane) and a3 (vorticity) averaged over the last half
(``analysis.keller_skalak_axes``, recorded every 0.05 tau in ``axes.csv``).

Keller and Skalak (``analysis.keller_skalak_b``): B = f0 [f1 + 1 / (f1 (1 + f2 (lambda - 1) + X))], with X the
membrane viscosity's term, which this script takes from the lambda = 1 runs of the same collision rule (the X >= 0
that gives their measured theta for their axes, 0 where theta is at or above the angle at X = 0; mean over the
seeds). For each lambda the theory's theta for the axes measured at that lambda, and lambda_c for the lambda = 1
axes. The table (``results/contrast.csv``) gives per rule and lambda the mean over the seeds of theta with the
spread between them as the error (standard error of the seed means; the block error where there is one seed),
beside the theory's.

    PY contrast.py [--collision MPC-AT+a] [--ratios 1 2 3 4 6 8] [--seeds 11] [--rate 1.0] [--taus 20]
                   [--workers 1] [--plot-only]

Writes results/contrast.csv, results/contrast_runs.csv and figures/contrast.png (every rule's runs in the folder).
"""
import argparse
import math
import os
import time

import numpy as np

import causes
import paper
from openmmvesicle import analysis, reporters, runs

REDUCED_VOLUME = 0.85
AXES_EVERY = 0.05    # tau between the axes' records
RUN_COLUMNS = ["collision", "viscosity_ratio", "seed", "shear_rate_star", "motion", "settled", "inclination_mean",
               "inclination_error", "inclination_std", "rotation_rate", "asphericity_mean", "asphericity_error",
               "a1", "a2", "a3",
               "taus_simulated", "mass_inside", "seconds_per_tau"]
TABLE_COLUMNS = ["collision", "viscosity_ratio", "seeds", "motions", "settled", "theta_mean", "theta_error", "theta_std",
                 "rotation_rate",
                 "axis_ratio", "theta_keller_skalak", "lambda_c_keller_skalak", "membrane_term"]


def vesicle():
    """The prepared V* = 0.85 vesicle (npz path), made once."""
    path = os.path.join(paper.HERE, "data", "vesicle_prolate_v%03d.npz" % round(100 * REDUCED_VOLUME))
    if not os.path.exists(path):
        runs.prepared_vesicle(500, "prolate", REDUCED_VOLUME, path=path)
    return path


class AxesReporter(causes.TauRowReporter):
    """t/tau and the Keller-Skalak axes a1, a2, a3 (nm) of membrane 0."""
    header = "t_over_tau,a1,a2,a3"
    positions = True

    def values(self, simulation, state):
        import openmm
        x = state.getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        return [self.t_over_tau(state)] + list(analysis.keller_skalak_axes(x))


def run_row(directory):
    """The row of one run from its trace and axes files (finished or not)."""
    path = os.path.join(directory, "trace.csv")
    t, alpha, theta = paper.trace(path)
    row = paper.describe(t, alpha, theta, tail=0.5)
    keep = t >= t[-1] / 2
    row["inclination_std"] = round(float(np.std(theta[keep])), 4)
    trace = [r for r in reporters.read_rows(path) if r["membrane"] == "0"]
    omega = np.array([float(r["rotation_rate"]) for r in trace])     # 1/ps, about the vorticity
    tau = float(trace[-1]["time_ps"]) / float(trace[-1]["t_over_tau"])
    row["rotation_rate"] = round(float(omega[keep].mean()) * tau, 4)
    axes = reporters.read_rows(os.path.join(directory, "axes.csv"))
    ta = np.array([float(r["t_over_tau"]) for r in axes])
    a = np.array([[float(r[k]) for k in ("a1", "a2", "a3")] for r in axes])
    late = ta >= ta[-1] / 2
    for k, name in enumerate(("a1", "a2", "a3")):
        row[name] = round(float(a[late, k].mean()), 4)
    return row


def contrast_task(point):
    """One run (a sweep task): point = {collision, viscosity_ratio, seed, shear_rate_star, max_taus}; in pieces
    (causes.advance_in_pieces) from the checkpoint in its directory. Returns :func:`run_row`'s row with the inside mass and the cost."""
    d = point["directory"]
    start = time.time()

    def make_run(taus):
        run = runs.shear(point["shear_rate_star"], taus=taus, vesicle=vesicle(), output=os.path.join(d, "trace"),
                         threads=int(os.environ.get("PAPER_THREADS", "1")), seed=point["seed"],
                         checkpoint=os.path.join(d, "run.chk"), viscosity_ratio=point["viscosity_ratio"],
                         collision=point["collision"])
        run.reporters.append(AxesReporter(os.path.join(d, "axes.csv"), int(round(AXES_EVERY * run.tau / runs.DT)),
                                          run.tau, append=os.path.exists(run.checkpoint)))
        return run

    simulated, run = causes.advance_in_pieces(d, point["max_taus"], make_run)
    mass = run.parameters["mass_inside"] if run is not None else float("nan")
    row = run_row(d)
    row.update({"mass_inside": round(mass, 4),
                "seconds_per_tau": paper.seconds_per_tau(start, simulated, run)})
    return row


def membrane_term(row):
    """Keller-Skalak's X for a lambda = 1 run: the X >= 0 that gives its theta for its axes, and 0 where its theta
    is at or above the angle at X = 0 (the best X >= 0: a membrane viscosity too small to lower theta measurably);
    NaN where theta <= 0."""
    a = [float(row[k]) for k in ("a1", "a2", "a3")]
    theta = float(row["inclination_mean"])
    x = analysis.keller_skalak_membrane_term(*a, theta)
    if math.isnan(x) and 0 < theta and theta >= analysis.keller_skalak_angle(*a, membrane=0.0):
        return 0.0
    return x


def table(rows):
    """Per collision rule and lambda: the seeds' mean theta with the spread between them, the motions, and
    Keller-Skalak's theta and lambda_c with X from that rule's lambda = 1 runs (NaN where there are none, or no
    X >= 0 fits them)."""
    out = []
    for collision in sorted({r["collision"] for r in rows}):
        out += _rule_table([r for r in rows if r["collision"] == collision], collision)
    return out


def _rule_table(rows, collision):
    by_ratio = {}
    for r in rows:
        by_ratio.setdefault(float(r["viscosity_ratio"]), []).append(r)
    reference = by_ratio.get(1.0, [])
    xs = [membrane_term(r) for r in reference if r["motion"] == "tank-treading"]
    xs = [x for x in xs if not math.isnan(x)]
    membrane = float(np.mean(xs)) if xs else float("nan")
    axes1 = [np.mean([float(r[k]) for r in reference]) for k in ("a1", "a2", "a3")] if reference else None
    lambda_c = (analysis.keller_skalak_critical_ratio(*axes1, membrane=membrane)
                if axes1 is not None and not math.isnan(membrane) else float("nan"))
    out = []
    for lam in sorted(by_ratio):
        group = by_ratio[lam]
        thetas = np.array([float(r["inclination_mean"]) for r in group])
        if len(group) > 1:
            error = float(thetas.std(ddof=1) / math.sqrt(len(group)))
        else:
            error = float(group[0]["inclination_error"])
        axes = [np.mean([float(r[k]) for r in group]) for k in ("a1", "a2", "a3")]
        theory = (analysis.keller_skalak_angle(*axes, viscosity_ratio=lam, membrane=membrane)
                  if not math.isnan(membrane) else float("nan"))
        rates = [float(r["rotation_rate"]) for r in group if r.get("rotation_rate") not in (None, "")]
        out.append({"collision": collision, "viscosity_ratio": lam, "seeds": len(group),
                    "motions": "/".join(sorted({r["motion"] for r in group})),
                    "settled": sum(int(r["settled"]) for r in group), "theta_mean": round(float(thetas.mean()), 4),
                    "theta_error": round(error, 4),
                    "theta_std": round(float(np.mean([float(r["inclination_std"]) for r in group])), 4),
                    "rotation_rate": round(float(np.mean(rates)), 4) if rates else float("nan"),
                    "axis_ratio": round(axes[0] / axes[1], 4), "theta_keller_skalak": round(theory, 4),
                    "lambda_c_keller_skalak": round(lambda_c, 3), "membrane_term": round(membrane, 4)})
    return out


def plot(rows, summary, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4.2))
    for k, collision in enumerate(sorted({s["collision"] for s in summary})):
        colour = "C%d" % (2 * k)
        for r in rows:
            if r["collision"] == collision:
                tumbled = r["motion"] == "tumbling"
                ax.plot(float(r["viscosity_ratio"]), float(r["inclination_mean"]), "x" if tumbled else ".",
                        color=colour, alpha=0.5)
        mine = [s for s in summary if s["collision"] == collision]
        lam = [s["viscosity_ratio"] for s in mine]
        ax.errorbar(lam, [s["theta_mean"] for s in mine], [s["theta_error"] for s in mine], fmt="o", color=colour,
                    label="%s (mean of the seeds)" % collision)
        theory = [s["theta_keller_skalak"] for s in mine]
        if not all(math.isnan(x) for x in theory):
            ax.plot(lam, theory, "s--", color="C%d" % (2 * k + 1), mfc="none",
                    label="Keller-Skalak, %s's axes and X" % collision)
        if mine and not math.isnan(mine[0]["lambda_c_keller_skalak"]):
            ax.axvline(mine[0]["lambda_c_keller_skalak"], color="C%d" % (2 * k + 1), lw=0.8, ls=":")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("viscosity ratio lambda = eta_in / eta_out (dotted: Keller-Skalak lambda_c)")
    ax.set_ylabel("inclination theta (rad); x: tumbled")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=120)


def ratio(text):
    """A lambda of the command line as the sweep's points hold it: 4 for "4" or "4.0" (one folder per lambda)."""
    value = float(text)
    return int(value) if value.is_integer() else value


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ratios", type=ratio, nargs="+", default=[1, 2, 3, 4, 6, 8])
    parser.add_argument("--seeds", type=int, nargs="+", default=[11])
    parser.add_argument("--collision", default="MPC-AT+a", choices=sorted(runs.COLLISIONS),
                        help="the solvent's collision rule (default MPC-AT+a)")
    parser.add_argument("--rate", type=float, default=1.0, help="gamma* (default 1)")
    parser.add_argument("--taus", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--scheduler", default=None)
    parser.add_argument("--plot-only", action="store_true")
    args = parser.parse_args()
    points = [{"collision": args.collision, "viscosity_ratio": lam, "seed": s, "shear_rate_star": args.rate,
               "max_taus": args.taus}
              for lam in args.ratios for s in args.seeds]
    if args.plot_only:
        rows = paper.sweep.load_results(os.path.join(paper.RUNS, "contrast"))
    else:
        vesicle()
        rows = paper.run_sweep(contrast_task, points, "contrast", args.workers, args.scheduler)
    rows = [dict(r, **{k: r.get(k) for k in RUN_COLUMNS}) for r in rows]
    paper.write_csv(os.path.join(paper.RESULTS, "contrast_runs.csv"),
                    sorted(rows, key=lambda r: (r["collision"], float(r["viscosity_ratio"]), int(r["seed"]))),
                    RUN_COLUMNS)
    summary = table(rows)
    paper.write_csv(os.path.join(paper.RESULTS, "contrast.csv"), summary, TABLE_COLUMNS)
    for s in summary:
        print(s)
    if rows:
        plot(rows, summary, os.path.join(paper.FIGURES, "contrast.png"))


if __name__ == "__main__":
    main()
