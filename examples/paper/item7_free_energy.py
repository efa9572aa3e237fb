#!/usr/bin/env python3
"""Item 7, first part: the free energy F(alpha) of the V* = 0.59 vesicle at rest (kappa = 20 kT, 500 vertices),
from umbrella windows on the asphericity (``builders.asphericity_restraint``, ``paper.equilibrium_task``).

The windows' springs are stiff (alpha is stiff: at rest the discocyte's alpha moves by less than 0.01), so the
windows barely overlap; F is therefore integrated from the mean force of each window (umbrella integration,
Kastner & Thiel, J. Chem. Phys. 123, 144104 (2005)): dF/dalpha at the window's mean <alpha> is
-k (<alpha> - alpha0), its error k times the standard error of <alpha> (10 blocks); F follows by the trapezoidal
rule, its error by adding the segments' errors in quadrature (counted from the minimum, F = 0 there). Windows up to alpha0 = 0.5 start from the
discocyte, from 0.5 up from the prolate (0.5 from both, a check of hysteresis).

Usage: examples/paper/item7_free_energy.py [--steps 30000] [--workers 2] [--plot-only]
Writes runs/item7/ (resumable), results/free_energy.csv (alpha, F/kappa, error) and figures/item7_free_energy.png."""
import argparse
import os

import numpy as np

import paper

KAPPA = 20.0   # kT


def points(steps, stiffness, seed):
    out = []
    for a0 in np.round(np.arange(0.15, 0.851, 0.05), 3):
        shapes = (["discocyte"] if a0 <= 0.5 else []) + (["prolate"] if a0 >= 0.5 else [])
        for s in shapes:
            out.append({"start_shape": s, "alpha0": float(a0), "stiffness": stiffness, "steps": steps,
                        "sample_every": 100, "seed": seed})
    return out


def integrate(rows):
    """(alpha, F/kappa, error, dF/dalpha / kappa, its error, branch) from the windows' rows by umbrella
    integration: every window is one point at its mean alpha, the points sorted by it. The two windows at
    alpha0 = 0.5 (one per starting shape) stay separate points: their mean forces differ (hysteresis: the
    discocyte's branch, stretched, and the prolate's, squeezed, do not turn into each other within a window), so
    F is continued from the discocyte's branch to the prolate's across the 0.01 between their means."""
    pts = sorted(((float(r["alpha_mean"]), -float(r["stiffness"]) * (float(r["alpha_mean"]) - float(r["alpha0"])),
                   float(r["stiffness"]) * float(r["alpha_error"]), r["start_shape"]) for r in rows))
    mean = np.array([p[0] for p in pts])
    force = np.array([p[1] for p in pts]) / KAPPA
    error = np.array([p[2] for p in pts]) / KAPPA
    branch = [p[3] for p in pts]
    steps = np.diff(mean)
    f = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * steps)])
    fe = np.concatenate([[0.0], np.sqrt(np.cumsum((0.5 * steps) ** 2 * (error[1:] ** 2 + error[:-1] ** 2)))])
    low = int(np.argmin(f))
    fe = np.sqrt(np.abs(fe ** 2 - fe[low] ** 2))    # the segments between the point and the minimum
    f -= f[low]
    return mean, f, fe, force, error, branch


def main():
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), seed=1, setup=False)
    parser.add_argument("--steps", type=int, default=30000, help="MD steps per window (5 fs each)")
    parser.add_argument("--stiffness", type=float, default=20000.0, help="window spring (kJ/mol = kT)")
    a = parser.parse_args()
    from openmmvesicle import sweep
    directory = os.path.join(paper.RUNS, "item7")
    rows = sweep.load_results(directory) if a.plot_only else paper.run_sweep(
        paper.equilibrium_task, points(a.steps, a.stiffness, a.seed), "item7", a.workers, a.scheduler)
    alpha, f, fe, force, ferr, branch = integrate(rows)
    paper.write_csv(os.path.join(paper.RESULTS, "free_energy.csv"),
                    [{"alpha": "%.4f" % x, "F_over_kappa": "%.4f" % y, "F_error": "%.4f" % z,
                      "dF_dalpha_over_kappa": "%.3f" % g, "dF_error": "%.3f" % h, "branch": b}
                     for x, y, z, g, h, b in zip(alpha, f, fe, force, ferr, branch)],
                    ["alpha", "F_over_kappa", "F_error", "dF_dalpha_over_kappa", "dF_error", "branch"])
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for name, colour in (("discocyte", "tab:blue"), ("prolate", "tab:red")):
        sel = np.array([b == name for b in branch])
        ax.errorbar(alpha[sel], f[sel], yerr=fe[sel], fmt="o-", color=colour, capsize=2,
                    label="windows started from the " + name)
    ax.legend(fontsize=7)
    ax.set_xlabel(r"asphericity $\alpha$")
    ax.set_ylabel(r"$F/\kappa$")
    ax.set_title(r"V* = 0.59, $\kappa$ = 20 kT, 500 vertices", fontsize=9)
    fig.tight_layout()
    os.makedirs(paper.FIGURES, exist_ok=True)
    fig.savefig(os.path.join(paper.FIGURES, "item7_free_energy.png"), dpi=110)
    for row in zip(alpha, f, fe):
        print("%.3f %.3f +- %.3f" % row)


if __name__ == "__main__":
    main()
