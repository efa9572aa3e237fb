#!/usr/bin/env python3
"""Item 2 of the paper: at eta*_mb about 0 (here the calibration's floor, eta*_mb = 0.4) both shapes tank-tread at
all shear rates, and the discocyte turns prolate for gamma* >~ 1.4 and keeps its shape below.

A sweep over gamma* = 0.5 ... 3 in steps of 0.25 from the discocyte (``--taus`` each), and from the prolate at a
few rates; the threshold is the midpoint between the highest rate at which the discocyte kept its shape and the
lowest at which it turned prolate, its uncertainty half their distance (if the shapes are not ordered so, no
threshold is given).

Usage: examples/paper/item2_threshold.py [--taus 8] [--workers 2] [--plot-only]
Writes runs/item2/ (resumable), the rows of results/shear_phases.csv, results/shear_threshold.csv and
figures/item2_threshold.png."""
import argparse
import os

import numpy as np

import paper

ETA = 0.4
RATES = [round(float(g), 2) for g in np.arange(0.5, 3.001, 0.25)]
PROLATE_RATES = (0.5, 1.5, 2.5)


def points(taus, seed, setup="recorded"):
    return ([paper.shear_point(ETA, g, "discocyte", taus, seed, setup) for g in RATES] +
            [paper.shear_point(ETA, g, "prolate", min(taus, 6.0), seed, setup) for g in PROLATE_RATES])


def threshold(rows, eta=ETA):
    """(threshold, uncertainty) of the discocyte-to-prolate transition from the discocyte rows at ``eta``, or
    (nan, nan) if the kept and the turned shapes are not separated by one rate."""
    rows = [r for r in rows if r["start_shape"] == "discocyte" and abs(float(r["eta_mb_star"]) - eta) < 1e-9]
    kept = [float(r["shear_rate_star"]) for r in rows if r["final_shape"] == "discocyte"]
    turned = [float(r["shear_rate_star"]) for r in rows if r["final_shape"] != "discocyte"]
    return paper.bracket(kept, turned)


def plot(rows, png):
    plt = paper.pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(5, 5), sharex=True)
    for shape, colour in (("discocyte", "tab:blue"), ("prolate", "tab:red")):
        sel = sorted((r for r in rows if r["start_shape"] == shape), key=lambda r: float(r["shear_rate_star"]))
        if not sel:
            continue
        g = [float(r["shear_rate_star"]) for r in sel]
        top.errorbar(g, [float(r["asphericity_mean"]) for r in sel], [float(r["asphericity_error"]) for r in sel],
                     fmt="o-", color=colour, label="from " + shape, capsize=2)
        bottom.errorbar(g, [float(r["inclination_mean"]) for r in sel],
                        [float(r["inclination_error"]) for r in sel], fmt="o-", color=colour, capsize=2)
    top.set_ylabel(r"$\langle\alpha\rangle$ (last third)")
    top.set_ylim(0, 1)
    top.legend(fontsize=8)
    bottom.set_ylabel(r"$\langle\theta\rangle$ (rad)")
    bottom.set_xlabel(r"$\dot\gamma^*$")
    top.set_title(r"$\eta^*_{mb}$ = %g" % ETA, fontsize=9)
    paper.save_figure(fig, png)


def main():
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), taus=8.0)
    a = parser.parse_args()
    rows = paper.rows_of(paper.shear_task, points(a.taus, a.seed, a.setup), "item2", a)
    paper.update_shear_phases(rows, "2", a)
    g, dg = threshold(rows)
    paper.write_csv(paper.result_path("shear_threshold.csv", a),
                    [{"eta_mb_star": ETA, "threshold_shear_rate_star": g, "uncertainty": dg,
                      "runs": sum(r["start_shape"] == "discocyte" for r in rows)}],
                    ["eta_mb_star", "threshold_shear_rate_star", "uncertainty", "runs"])
    plot(rows, paper.figure_path("item2_threshold.png", a))
    for r in sorted(rows, key=lambda r: (r["start_shape"], float(r["shear_rate_star"]))):
        print(r["start_shape"], r["shear_rate_star"], r["motion"], r["final_shape"], r["asphericity_mean"],
              r["inclination_mean"])
    print("threshold gamma* = %.3g +- %.2g" % (g, dg))


if __name__ == "__main__":
    main()
