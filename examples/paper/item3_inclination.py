#!/usr/bin/env python3
"""Item 3 of the paper: the inclination angle theta falls with the membrane viscosity eta*_mb, faster for the
prolate than for the discocyte, until tank-treading turns into tumbling at a small positive theta.

A sweep over eta*_mb = 0.4 ... 3 (the calibrated range) at gamma* = 1 (below the paper's discocyte-to-prolate
threshold; ours lies lower, item 2) from both shapes; each run's motion and mean theta over its last third
(standard error of 4 blocks). The tank-treading -> tumbling transition is bracketed by the largest eta*_mb that tank-treads and the
smallest that tumbles.

Usage: examples/paper/item3_inclination.py [--taus 10] [--shear 1.0] [--workers 2] [--plot-only]
Writes runs/item3/ (resumable), the rows of results/shear_phases.csv and figures/item3_inclination.png."""
import argparse
import os

import paper

ETAS = (0.4, 1.0, 1.62, 2.4, 3.0)


def points(taus, shear, seed, etas=ETAS, setup="recorded"):
    return [paper.shear_point(e, shear, s, taus, seed, setup)
            for s in ("discocyte", "prolate") for e in etas]


def plot(rows, png):
    plt = paper.pyplot()
    fig, ax = plt.subplots(figsize=(5, 3.8))
    for shape, colour in (("discocyte", "tab:blue"), ("prolate", "tab:red")):
        sel = sorted((r for r in rows if r["start_shape"] == shape), key=lambda r: float(r["eta_mb_star"]))
        tt = [r for r in sel if r["motion"] == "tank-treading"]
        tu = [r for r in sel if r["motion"] != "tank-treading"]
        ax.errorbar([float(r["eta_mb_star"]) for r in tt], [float(r["inclination_mean"]) for r in tt],
                    [float(r["inclination_error"]) for r in tt], fmt="o-", color=colour, capsize=2,
                    label="from %s, tank-treading" % shape)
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
    a = parser.parse_args()
    rows = paper.rows_of(paper.shear_task, points(a.taus, a.shear, a.seed, a.etas, a.setup), "item3", a)
    paper.update_shear_phases(rows, "3", a)
    plot(rows, paper.figure_path("item3_inclination.png", a))
    for r in sorted(rows, key=lambda r: (r["start_shape"], float(r["eta_mb_star"]))):
        print(r["start_shape"], r["eta_mb_star"], r["motion"], r["final_shape"], r["inclination_mean"], "+-",
              r["inclination_error"], r["asphericity_mean"])


if __name__ == "__main__":
    main()
