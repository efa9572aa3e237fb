#!/usr/bin/env python3
"""Item 3 of the paper: the inclination angle theta falls with the membrane viscosity eta*_mb, faster for the
prolate than for the discocyte, until tank-treading turns into tumbling at a small positive theta.

A sweep over eta*_mb = 0.4 ... 3 (the calibrated range) at gamma* = 1 (below the paper's discocyte-to-prolate
threshold; ours lies lower, item 2) from both shapes; each run's motion and mean theta over its last third
(standard error of 4 blocks). The tank-treading -> tumbling transition is bracketed by the largest eta*_mb that tank-treads and the
smallest that tumbles.

With several seeds (--seed) the figure shows per point and final shape the mean theta of the seeds that
tank-treaded, its error from their spread, and every run.

Usage: examples/paper/item3_inclination.py [--taus 10] [--shear 1.0] [--etas 0.4 3.0] [--shapes prolate] [--seed 3]
[--workers 2] [--plot-only]
Writes runs/item3/ (resumable), the rows of results/shear_phases.csv and figures/item3_inclination.png."""
import argparse
import os

import numpy as np

import paper

ETAS = (0.4, 1.0, 1.62, 2.4, 3.0)


def points(taus, shear, seed, etas=ETAS, setup="recorded", shapes=("discocyte", "prolate")):
    """The sweep points: each start shape at each eta*_mb, at gamma* = shear."""
    return [paper.shear_point(e, shear, s, taus, seed, setup) for s in shapes for e in etas]


# The other sweeps of the new setup whose discocyte runs at a rate of this sweep are item 3's points too: item 5's
# grid (eta*_mb 1.0 ... 3.0) and the causes study's orientation runs (item 2's, at eta*_mb = 0.4).
SAME_SETUP_SWEEPS = ("item5_new", "causes_orientation")


def discocytes_elsewhere(shear, sweeps=SAME_SETUP_SWEEPS):
    """The finished discocyte runs at gamma* = shear of the other sweeps of the new setup (``sweeps``, folders under
    runs/), described again from their traces (:func:`paper.described_rows`), with start_shape "discocyte" and
    the sweep's name in "sweep". They ran 20 tau (item 3's own runs: --taus); their motion and theta are taken
    over the last third, as for every run."""
    keep = lambda r: float(r["shear_rate_star"]) == shear and r.get("start_shape", "discocyte") == "discocyte"
    return [dict(r, start_shape="discocyte", sweep=name) for name in sweeps
            for r in paper.described_rows(os.path.join(paper.RUNS, name), keep)]


def summary(rows):
    """Per start shape, eta*_mb and final shape of the runs that tank-treaded (sorted): their number and mean theta
    with its error (the standard error of the spread between seeds where there are two or more, else the one run's
    own, from 4 blocks of its last third); and per start shape and eta*_mb the runs that tumbled (final_shape
    "tumbling", theta nan). A list of dicts. The mean is never taken over runs that ended in different shapes."""
    out = []
    for shape in ("discocyte", "prolate"):
        for eta in sorted({float(r["eta_mb_star"]) for r in rows if r["start_shape"] == shape}):
            sel = [r for r in rows if r["start_shape"] == shape and float(r["eta_mb_star"]) == eta]
            tumbled = [r for r in sel if r["motion"] != "tank-treading"]
            for final in sorted({r["final_shape"] for r in sel if r["motion"] == "tank-treading"}):
                tt = [r for r in sel if r["motion"] == "tank-treading" and r["final_shape"] == final]
                theta = np.array([float(r["inclination_mean"]) for r in tt])
                error = (float(theta.std(ddof=1) / np.sqrt(len(tt))) if len(tt) >= 2
                         else float(tt[0]["inclination_error"]))
                out.append({"start_shape": shape, "eta_mb_star": eta, "final_shape": final, "runs": len(tt),
                            "of": len(sel), "theta": float(theta.mean()), "theta_error": error})
            if tumbled:
                out.append({"start_shape": shape, "eta_mb_star": eta, "final_shape": "tumbling",
                            "runs": len(tumbled), "of": len(sel), "theta": float("nan"), "theta_error": float("nan")})
    return out


def trend(rows, start_shape, final_shape):
    """The straight line theta = a + b eta*_mb through the runs from ``start_shape`` that tank-treaded as
    ``final_shape`` (one point per run, least squares): {"runs", "slope", "slope_error", "intercept",
    "intercept_error"}, the errors from the scatter of the runs about the line (so from the spread between seeds
    and between eta*_mb); None with fewer than 3 runs or fewer than 2 values of eta*_mb."""
    tt = [r for r in rows if r["start_shape"] == start_shape and r["motion"] == "tank-treading"
          and r["final_shape"] == final_shape]
    eta = np.array([float(r["eta_mb_star"]) for r in tt])
    theta = np.array([float(r["inclination_mean"]) for r in tt])
    if len(tt) < 3 or len(set(eta)) < 2:
        return None
    design = np.column_stack([np.ones(len(eta)), eta])
    coef = np.linalg.lstsq(design, theta, rcond=None)[0]
    dof = len(eta) - 2
    variance = float(np.sum((theta - design @ coef) ** 2)) / dof if dof > 0 else float("nan")
    cov = variance * np.linalg.inv(design.T @ design)
    return {"runs": len(tt), "slope": float(coef[1]), "slope_error": float(np.sqrt(cov[1, 1])),
            "intercept": float(coef[0]), "intercept_error": float(np.sqrt(cov[0, 0]))}


def plot(rows, png):
    """theta against eta*_mb (:func:`summary`): per start shape (marker) and final shape (colour) the mean over the
    tank-treading seeds, error from their spread, with every run as a small dot; the runs that tumbled as crosses
    at theta = 0."""
    plt = paper.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.8))
    table = summary(rows)
    colours = {"discocyte": "tab:blue", "prolate": "tab:red", "oscillating": "tab:purple"}
    for shape, marker in (("discocyte", "o"), ("prolate", "s")):
        for final in sorted({s["final_shape"] for s in table if s["start_shape"] == shape} - {"tumbling"}):
            sel = [s for s in table if s["start_shape"] == shape and s["final_shape"] == final]
            colour = colours.get(final, "0.4")
            ax.errorbar([s["eta_mb_star"] for s in sel], [s["theta"] for s in sel], [s["theta_error"] for s in sel],
                        fmt=marker + "-", color=colour, mfc="none" if shape == "prolate" else colour, capsize=2,
                        label="from %s, tank-treading %s" % (shape, final))
            tt = [r for r in rows if r["start_shape"] == shape and r["motion"] == "tank-treading"
                  and r["final_shape"] == final]
            ax.plot([float(r["eta_mb_star"]) for r in tt], [float(r["inclination_mean"]) for r in tt], ".",
                    color=colour, ms=3, alpha=0.6)
        tu = [r for r in rows if r["start_shape"] == shape and r["motion"] != "tank-treading"]
        if tu:
            ax.plot([float(r["eta_mb_star"]) for r in tu], [0.0] * len(tu), "x", color="k" if shape == "prolate"
                    else "0.5", ms=9, label="from %s, %s" % (shape, "/".join(sorted({r["motion"] for r in tu}))))
    ax.axhline(0, color="0.6", lw=0.8)
    ax.set_xlabel(r"$\eta^*_{mb}$")
    ax.set_ylabel(r"$\langle\theta\rangle$ (rad)")
    ax.legend(fontsize=7)
    paper.save_figure(fig, png)


def main():
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), taus=10.0)
    parser.add_argument("--shear", type=float, default=1.0)
    parser.add_argument("--etas", type=float, nargs="+", default=list(ETAS), help="eta*_mb values to run")
    parser.add_argument("--shapes", nargs="+", choices=("discocyte", "prolate"), default=["discocyte", "prolate"],
                        help="the starting shapes")
    a = parser.parse_args()
    # (A longer --taus than a finished sweep's continues its runs: paper.shear_task.)
    rows = paper.rows_of(paper.shear_task, points(a.taus, a.shear, a.seed, a.etas, a.setup, a.shapes), "item3", a)
    paper.update_shear_phases(rows, "3", a)
    # The figure and the table from every finished run of the sweep at this rate (all seeds), not only these.
    every = argparse.Namespace(**dict(vars(a), plot_only=True))
    rows = paper.longest([r for r in paper.rows_of(paper.shear_task, [], "item3", every)
                          if float(r["shear_rate_star"]) == a.shear])
    if a.setup == "new":
        rows += discocytes_elsewhere(a.shear)
    plot(rows, paper.figure_path("item3_inclination.png", a))
    for r in sorted(rows, key=lambda r: (r["start_shape"], float(r["eta_mb_star"]), int(r["seed"]))):
        print(r["start_shape"], r["eta_mb_star"], "seed", r["seed"], r["motion"], r["final_shape"],
              r["inclination_mean"], "+-", r["inclination_error"], r["asphericity_mean"])
    for s in summary(rows):
        what = ("tumbled" if s["final_shape"] == "tumbling" else
                "tank-tread as a %s at theta = %.3f +- %.3f" % (s["final_shape"], s["theta"], s["theta_error"]))
        print("from the %s at eta*_mb = %g: %d of %d runs %s" % (s["start_shape"], s["eta_mb_star"], s["runs"],
                                                                s["of"], what))
    for start in ("discocyte", "prolate"):
        for final in ("discocyte", "prolate"):
            line = trend(rows, start, final)
            if line:
                print("from the %s, tank-treading as a %s (%d runs): theta = (%.3f +- %.3f) + (%.3f +- %.3f) eta*_mb"
                      % (start, final, line["runs"], line["intercept"], line["intercept_error"], line["slope"],
                         line["slope_error"]))


if __name__ == "__main__":
    main()
