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


def points(taus, seed, setup="recorded"):
    return [paper.shear_point(ETA, g, "prolate", taus, seed, setup) for g in RATES]


def plot(directory, rows, png):
    """alpha(t) above theta(t), one column per shear rate and one pair of rows per seed."""
    plt = paper.pyplot()
    rates = sorted({float(r["shear_rate_star"]) for r in rows})
    seeds = sorted({int(r["seed"]) for r in rows})
    fig, axes = plt.subplots(2 * len(seeds), len(rates), figsize=(5 * len(rates), 2.6 * len(seeds) + 0.4),
                             sharex=True, squeeze=False)
    for row in rows:
        k, s = rates.index(float(row["shear_rate_star"])), 2 * seeds.index(int(row["seed"]))
        t, alpha, theta = paper.trace(os.path.join(paper.point_folder(directory, row), "trace.csv"))
        axes[s, k].plot(t, alpha, color="tab:blue")
        axes[s, k].set_ylim(0, 1)
        axes[s, k].set_title(r"$\eta^*_{mb}$ = %g, $\dot\gamma^*$ = %g, seed %d: %s, %s"
                             % (float(row["eta_mb_star"]), float(row["shear_rate_star"]), int(row["seed"]),
                                row["motion"], row["final_shape"]), fontsize=9)
        axes[s + 1, k].plot(t, theta, ".", ms=2, color="tab:red")
        axes[s + 1, k].set_ylim(-1.6, 1.6)
        axes[s, 0].set_ylabel(r"asphericity $\alpha$")
        axes[s + 1, 0].set_ylabel(r"$\theta$ (rad)")
    for k in range(len(rates)):
        axes[-1, k].set_xlabel(r"$t/\tau$")
    paper.save_figure(fig, png)


def main():
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), taus=60.0)
    a = parser.parse_args()
    directory = os.path.join(paper.RUNS, "item4" + paper.suffix(a))
    rows = paper.rows_of(paper.shear_task, points(a.taus, a.seed, a.setup), "item4", a)
    rows = sorted(rows, key=lambda r: (int(r["seed"]), float(r["shear_rate_star"])))
    paper.update_shear_phases(rows, "4", a)
    # The figure shows every seed run so far (a sweep of one seed returns its own rows only).
    everything = [dict(r, **paper.describe(*paper.trace(os.path.join(paper.point_folder(directory, r), "trace.csv"))))
                  for r in paper.sweep.load_results(directory)]
    plot(directory, everything, paper.figure_path("item4_figure2.png", a))
    for r in rows:
        print(r["seed"], r["shear_rate_star"], r["motion"], r["final_shape"], r["asphericity_mean"],
              r["inclination_mean"])


if __name__ == "__main__":
    main()
