#!/usr/bin/env python3
"""Item 4 of the paper (its figs. 2a, 2b): eta*_mb = 1.62, a prolate in shear at gamma* = 1.84 (it tumbles, then
after a pi or 2 pi turn becomes a tank-treading discocyte) and 2.76 (it keeps tumbling, with shape oscillations
between prolate and discocyte), alpha(t) and theta(t) over 60 tau.

Usage: examples/paper/item4_figure2.py [--taus 60] [--workers 2] [--plot-only]
Writes runs/item4/ (resumable), figures/item4_figure2.png and the rows of results/shear_phases.csv."""
import argparse
import os

import paper

RATES = (1.84, 2.76)
ETA = 1.62


def points(taus, seed):
    return [{"eta_mb_star": ETA, "shear_rate_star": g, "start_shape": "prolate", "taus": taus, "seed": seed}
            for g in RATES]


def plot(directory, rows, png):
    plt = paper.pyplot()
    fig, axes = plt.subplots(2, len(rows), figsize=(5 * len(rows), 5), sharex=True, squeeze=False)
    for k, row in enumerate(rows):
        p = {"eta_mb_star": float(row["eta_mb_star"]), "shear_rate_star": float(row["shear_rate_star"])}
        t, alpha, theta = paper.trace(os.path.join(paper.point_folder(directory, row), "trace.csv"))
        axes[0, k].plot(t, alpha, color="tab:blue")
        axes[0, k].set_ylim(0, 1)
        axes[0, k].set_title(r"$\eta^*_{mb}$ = %g, $\dot\gamma^*$ = %g: %s, %s"
                             % (p["eta_mb_star"], p["shear_rate_star"], row["motion"], row["final_shape"]),
                             fontsize=9)
        axes[1, k].plot(t, theta, ".", ms=2, color="tab:red")
        axes[1, k].set_ylim(-1.6, 1.6)
        axes[1, k].set_xlabel(r"$t/\tau$")
    axes[0, 0].set_ylabel(r"asphericity $\alpha$")
    axes[1, 0].set_ylabel(r"inclination $\theta$ (rad)")
    paper.save_figure(fig, png)


def main():
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), taus=60.0)
    a = parser.parse_args()
    directory = os.path.join(paper.RUNS, "item4")
    rows = paper.rows_of(paper.shear_task, points(a.taus, a.seed), "item4", a)
    rows = sorted(rows, key=lambda r: float(r["shear_rate_star"]))
    paper.update_shear_phases(rows, "4")
    plot(directory, rows, os.path.join(paper.FIGURES, "item4_figure2.png"))
    for r in rows:
        print(r["shear_rate_star"], r["motion"], r["final_shape"], r["asphericity_mean"], r["inclination_mean"])


if __name__ == "__main__":
    main()
