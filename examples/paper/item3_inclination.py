#!/usr/bin/env python3
"""Item 3 of the paper: the inclination angle theta falls with the membrane viscosity eta*_mb, faster for the
prolate than for the discocyte, until tank-treading turns into tumbling at a small positive theta.

A sweep over eta*_mb = 0.4 ... 3 (the calibrated range) at gamma* = 1 (below the paper's discocyte-to-prolate
threshold; ours lies lower, item 2) from both shapes; each run's motion and mean theta over its last third
(standard error of 4 blocks). The tank-treading -> tumbling transition is bracketed by the largest eta*_mb that tank-treads and the
smallest that tumbles.

With several seeds (--seed) the figure shows per point the mean theta of the seeds that tank-treaded, its error
from their spread, and every run.

Usage: examples/paper/item3_inclination.py [--taus 10] [--shear 1.0] [--etas 0.4 3.0] [--shapes prolate] [--seed 3]
[--workers 2] [--plot-only]
Writes runs/item3/ (resumable), the rows of results/shear_phases.csv and figures/item3_inclination.png."""
import argparse

import numpy as np

import paper

ETAS = (0.4, 1.0, 1.62, 2.4, 3.0)


def points(taus, shear, seed, etas=ETAS, setup="recorded", shapes=("discocyte", "prolate")):
    """The sweep points: each start shape at each eta*_mb, at gamma* = shear."""
    return [paper.shear_point(e, shear, s, taus, seed, setup) for s in shapes for e in etas]


def summary(rows):
    """Per start shape and eta*_mb (sorted): the seeds run, how many tumbled, and the mean theta of those that
    tank-treaded with its error: the standard error of the spread between seeds where two or more tank-treaded,
    else the one run's own (4 blocks of its last third). A list of dicts."""
    out = []
    for shape in ("discocyte", "prolate"):
        for eta in sorted({float(r["eta_mb_star"]) for r in rows if r["start_shape"] == shape}):
            sel = [r for r in rows if r["start_shape"] == shape and float(r["eta_mb_star"]) == eta]
            tt = [r for r in sel if r["motion"] == "tank-treading"]
            theta = np.array([float(r["inclination_mean"]) for r in tt])
            if len(tt) >= 2:
                error = float(theta.std(ddof=1) / np.sqrt(len(tt)))
            else:
                error = float(tt[0]["inclination_error"]) if tt else float("nan")
            out.append({"start_shape": shape, "eta_mb_star": eta, "seeds": len(sel),
                        "tumbling": sum(r["motion"] == "tumbling" for r in sel),
                        "prolate_at_end": sum(r["final_shape"] == "prolate" for r in sel),
                        "theta": float(theta.mean()) if len(tt) else float("nan"), "theta_error": error})
    return out


def plot(rows, png):
    """theta against eta*_mb per start shape (:func:`summary`: mean over the tank-treading seeds, error from their
    spread), with every run as a small dot and the runs that tumbled as crosses at theta = 0."""
    plt = paper.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.8))
    table = summary(rows)
    for shape, colour in (("discocyte", "tab:blue"), ("prolate", "tab:red")):
        sel = [s for s in table if s["start_shape"] == shape and s["seeds"] > s["tumbling"]]
        ax.errorbar([s["eta_mb_star"] for s in sel], [s["theta"] for s in sel], [s["theta_error"] for s in sel],
                    fmt="o-", color=colour, capsize=2, label="from %s, tank-treading" % shape)
        tt = [r for r in rows if r["start_shape"] == shape and r["motion"] == "tank-treading"]
        ax.plot([float(r["eta_mb_star"]) for r in tt], [float(r["inclination_mean"]) for r in tt], ".",
                color=colour, ms=3, alpha=0.6)
        tu = [r for r in rows if r["start_shape"] == shape and r["motion"] != "tank-treading"]
        if tu:
            ax.plot([float(r["eta_mb_star"]) for r in tu], [0.0] * len(tu), "x", color=colour, ms=9,
                    label="from %s, %s" % (shape, "/".join(sorted({r["motion"] for r in tu}))))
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
    rows = paper.rows_of(paper.shear_task, points(a.taus, a.shear, a.seed, a.etas, a.setup, a.shapes), "item3", a)
    paper.update_shear_phases(rows, "3", a)
    # The figure and the table from every finished run of the sweep at this rate (all seeds), not only these.
    a.plot_only = True
    rows = [r for r in paper.rows_of(paper.shear_task, [], "item3", a) if float(r["shear_rate_star"]) == a.shear]
    plot(rows, paper.figure_path("item3_inclination.png", a))
    for r in sorted(rows, key=lambda r: (r["start_shape"], float(r["eta_mb_star"]), int(r["seed"]))):
        print(r["start_shape"], r["eta_mb_star"], "seed", r["seed"], r["motion"], r["final_shape"],
              r["inclination_mean"], "+-", r["inclination_error"], r["asphericity_mean"])
    for s in summary(rows):
        print("from the %s at eta*_mb = %g: %d seeds, %d tumbled, %d prolate at the end; tank-treading theta = "
              "%.3f +- %.3f" % (s["start_shape"], s["eta_mb_star"], s["seeds"], s["tumbling"], s["prolate_at_end"],
                                s["theta"], s["theta_error"]))


if __name__ == "__main__":
    main()
