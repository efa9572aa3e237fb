#!/usr/bin/env python3
"""Item 3 of the paper, its second half: the measured inclination angles against Keller and Skalak's theory of
a tank-treading ellipsoid of fixed shape.

In that theory (as Noguchi and Gompper write it, with an inner fluid as viscous as the outer one, as here)

    d theta / dt = (gamma / 2) (-1 + B cos 2 theta),   B = f0 (f1 + 1 / (f1 (1 + X))),

f0 = 2 / (r + 1/r) and f1 = (r - 1/r) / 2 from the axis ratio r = a1 / a2 of the ellipsoid in the shear plane, and
X = f2 f3 eta*_mb the membrane's dissipation against the fluid's (f2, f3 depend on all three axes). A fixed
shape tank-treads at cos 2 theta = 1 / B while B > 1 and tumbles when B < 1: theta falls to 0 at the transition,
continuously. Without membrane viscosity (X = 0) B = (r^2 + 1) / (r^2 - 1), the largest theta the shape can
have: theta_0 = arccos((r^2 - 1) / (r^2 + 1)) / 2; a rigid body (X -> infinity) has Jeffery's
B = (r^2 - 1) / (r^2 + 1) < 1 and tumbles.

For every tank-treading run of items 2-5 this script takes the vesicle's last state (the run's checkpoint), the
axis ratio r of its vertices in the flow-gradient plane (square root of the ratio of the 2x2 gyration block's
eigenvalues; the ratio of the extents along those axes gives a second estimate), and from the run's mean theta
the X that Keller and Skalak's B needs to give that theta: X = 1 / (f1 (1 / (f0 cos 2 theta) - f1)) - 1 (no
positive X exists if theta > theta_0). If the theory holds, X grows in proportion to eta*_mb at a given shape.

With --setup new (the default, as for the other item scripts) it takes the tank-treading runs of the new setup
that kept their checkpoints (item 3's and item 5's sweeps: the orientation runs of item 2 kept none); --setup
recorded takes the committed runs of items 2-5 in the recorded setup.

Usage: examples/paper/item3_keller_skalak.py [--setup new|recorded] [--plot-only]
Writes results/keller_skalak[_new].csv and figures/item3_keller_skalak[_new].png."""
import argparse
import csv
import json
import math
import os
import tempfile

import numpy as np
import openmm

import paper
from openmmvesicle import analysis, io, runs, sweep

# The sweeps whose runs are measured, per setup.
ITEMS = {"recorded": ("item2", "item3", "item4", "item5"), "new": ("item3_new", "item5_new")}
COLUMNS = ["item", "eta_mb_star", "shear_rate_star", "start_shape", "final_shape", "asphericity_mean",
           "inclination_mean", "inclination_error", "axis_ratio", "axis_ratio_extent", "theta_ks0",
           "theta_ks0_extent", "theta_jeffery_b", "ks_x", "taus", "seed"]


def in_plane_axis_ratio(x, flow=0, gradient=2):
    """(r from the gyration block, r from the extents) of positions x in the flow-gradient plane."""
    d = x[:, [flow, gradient]] - x[:, [flow, gradient]].mean(axis=0)
    values, vectors = np.linalg.eigh(d.T @ d / len(d))
    r_gyration = math.sqrt(values[1] / values[0])
    p = d @ vectors
    extent = p.max(axis=0) - p.min(axis=0)
    return r_gyration, float(extent[1] / extent[0])


def theta_ks0(r):
    """Keller-Skalak's inclination without membrane viscosity (inner viscosity = outer): B = (r^2+1)/(r^2-1)."""
    return analysis.keller_skalak_angle(r, 1.0, 1.0)


def ks_x(r, theta):
    """The X = f2 f3 eta*_mb of Keller-Skalak's B that gives the inclination theta to a shape of axis ratio r (nan if
    no X >= 0 does: theta above theta_ks0(r), or theta <= 0)."""
    return analysis.keller_skalak_membrane_term(r, 1.0, 1.0, theta)


def last_positions(point, directory):
    """The vertex positions (nm) of a shear run's checkpoint."""
    with tempfile.TemporaryDirectory() as tmp:
        run = runs.shear(point["shear_rate_star"], taus=point["taus"], eta_mb_star=point["eta_mb_star"],
                         vesicle=paper.vesicle(point["start_shape"]), output=os.path.join(tmp, "trace"), threads=1,
                         seed=point["seed"], box=tuple(point.get("box", paper.SHEAR_BOX)),
                         symmetry_axis=point.get("symmetry_axis", "vorticity"))
        io.load_checkpoint(run, os.path.join(directory, "run.chk"), legacy=True)
        state = run.context.getState(getPositions=True)
        x = state.getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        del run
    return np.asarray(x)


def measure(items):
    """The rows of the tank-treading runs of the sweeps ``items`` (folders under runs/) that kept a checkpoint."""
    rows, seen = [], set()
    for item in items:
        # Each run once, by its longest simulation (a run continued to a longer taus is one run).
        for r in paper.longest(sweep.load_results(os.path.join(paper.RUNS, item))):
            point = json.loads(r["point"])
            key = (point["eta_mb_star"], point["shear_rate_star"], point["start_shape"], point["seed"])
            if key in seen:
                continue      # the same run in two items' sweeps (as in results/shear_phases.csv, once)
            seen.add(key)
            d = paper.point_folder(os.path.join(paper.RUNS, item), r)
            if not os.path.exists(os.path.join(d, "run.chk")):
                continue
            r.update(paper.describe(*paper.trace(os.path.join(d, "trace.csv"))))   # the present classification
            if r["motion"] != "tank-treading" or r.get("stopped"):
                continue      # (a stopped run's checkpoint is not its last state)
            x = last_positions(point, d)
            rg, re = in_plane_axis_ratio(x)
            theta = float(r["inclination_mean"])
            rows.append({"item": item[4:].replace("_new", ""), "eta_mb_star": point["eta_mb_star"],
                         "shear_rate_star": point["shear_rate_star"], "start_shape": point["start_shape"],
                         "final_shape": r["final_shape"], "asphericity_mean": r["asphericity_mean"],
                         "inclination_mean": r["inclination_mean"], "inclination_error": r["inclination_error"],
                         "axis_ratio": round(rg, 4), "axis_ratio_extent": round(re, 4),
                         "theta_ks0": round(theta_ks0(rg), 4), "theta_ks0_extent": round(theta_ks0(re), 4),
                         "theta_jeffery_b": round((rg * rg - 1) / (rg * rg + 1), 4),
                         "ks_x": round(ks_x(rg, theta), 4), "taus": r.get("taus_simulated") or point["taus"],
                         "seed": point["seed"]})
            print(rows[-1])
    return rows


def x_critical(r):
    """The X at which Keller-Skalak's B of a shape of axis ratio r reaches 1 (tank-treading -> tumbling)."""
    return analysis.keller_skalak_critical_membrane_term(r, 1.0)


def summary(rows, seed=1):
    """Per final shape: the median axis ratio, the slope c of X / X_c = c eta*_mb (each run's X over the X_c of
    its own axis ratio; least squares through 0, with the standard deviation of 1,000 bootstrap resamples of the
    runs) and the eta*_mb = 1 / c where Keller-Skalak's fixed shape would stop tank-treading; the free straight
    line X / X_c = a + b eta*_mb (a, b with their bootstrap errors, and the correlation coefficient; nan with fewer
    than 3 runs or one eta*_mb); and how many runs lie above theta_0 by more than 2 standard errors."""
    out = {}
    rng = np.random.default_rng(seed)
    for shape in ("discocyte", "prolate"):
        sel = [r for r in rows if r["final_shape"] == shape]
        if not sel:
            continue
        eta = np.array([float(r["eta_mb_star"]) for r in sel])
        x = np.array([float(r["ks_x"]) / x_critical(float(r["axis_ratio"])) for r in sel])
        ok = np.isfinite(x)
        e, xx = eta[ok], x[ok]
        slope = lambda e, xx: float((e * xx).sum() / (e * e).sum())
        boot = [slope(e[i], xx[i]) for i in (rng.integers(0, len(e), len(e)) for _ in range(1000))]
        r_med = float(np.median([float(r["axis_ratio"]) for r in sel]))
        above = sum(float(r["inclination_mean"]) - 2 * float(r["inclination_error"]) > float(r["theta_ks0"])
                    for r in sel)
        c = slope(e, xx)
        free = {"free_intercept": float("nan"), "free_intercept_error": float("nan"), "free_slope": float("nan"),
                "free_slope_error": float("nan"), "correlation": float("nan")}
        if len(e) >= 3 and len(set(e)) >= 2:
            line = lambda e, xx: np.polyfit(e, xx, 1) if len(set(e)) >= 2 else np.array([np.nan, np.nan])
            b, a = line(e, xx)
            fits = np.array([line(e[i], xx[i]) for i in (rng.integers(0, len(e), len(e)) for _ in range(1000))])
            free = {"free_intercept": float(a), "free_intercept_error": float(np.nanstd(fits[:, 1])),
                    "free_slope": float(b), "free_slope_error": float(np.nanstd(fits[:, 0])),
                    "correlation": float(np.corrcoef(e, xx)[0, 1])}
        out[shape] = {**free, "runs": len(sel), "with_x": int(ok.sum()), "axis_ratio": r_med, "slope": c,
                      "slope_error": float(np.std(boot)), "eta_critical": 1 / c, "above_theta0": int(above),
                      "theta0": theta_ks0(r_med)}
    return out


def shear_phases(setup="recorded"):
    """The rows of results/shear_phases.csv (setup "recorded") or results/shear_phases_new.csv ("new")."""
    with open(os.path.join(paper.RESULTS, "shear_phases%s.csv" % ("_new" if setup == "new" else "")), newline="") as f:
        return list(csv.DictReader(f))


def plot(rows, png, setup="recorded"):
    """theta against Keller-Skalak's theta_0 of the final shape (left) and X / X_c against eta*_mb (right), with
    the runs that did not tank-tread in the setup's table (results/shear_phases[_new].csv) marked at the top."""
    plt = paper.pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 3.8))
    s = summary(rows)
    for shape, colour in (("discocyte", "tab:blue"), ("prolate", "tab:red")):
        sel = [r for r in rows if r["final_shape"] == shape]
        if not sel:
            continue
        t0 = np.array([float(r["theta_ks0"]) for r in sel])
        t0e = np.array([float(r["theta_ks0_extent"]) for r in sel])
        th = np.array([float(r["inclination_mean"]) for r in sel])
        err = np.array([float(r["inclination_error"]) for r in sel])
        eta = np.array([float(r["eta_mb_star"]) for r in sel])
        left.errorbar(t0, th, err, xerr=np.abs(t0e - t0), fmt="o", color=colour, ms=4, capsize=2,
                      label="final shape %s" % shape)
        x = np.array([float(r["ks_x"]) / x_critical(float(r["axis_ratio"])) for r in sel])
        ok = np.isfinite(x)
        right.plot(eta[ok], x[ok], "o", color=colour, ms=4, label="final shape %s" % shape)
        right.plot(eta[~ok], np.zeros((~ok).sum()), "x", color=colour, ms=6,
                   label="%s: no X >= 0 fits" % shape)
        e = np.linspace(0, 3.2, 10)
        right.plot(e, s[shape]["slope"] * e, "-", color=colour, lw=0.8)
    right.axhline(1, color="k", ls=":", lw=1, label=r"$B = 1$: tumbling above")
    tumbling = [r for r in shear_phases(setup) if r["motion"] != "tank-treading"]
    for shape, colour in (("discocyte", "tab:blue"), ("prolate", "tab:red")):
        e = [float(r["eta_mb_star"]) for r in tumbling if r["start_shape"] == shape]
        if e:
            right.plot(e, [1.5] * len(e), "^", color=colour, ms=6, mfc="none",
                       label="not tank-treading from the %s" % shape)
    lim = [0, 0.8]
    left.plot(lim, lim, "k--", lw=0.8, label=r"$\theta = \theta_0$ (KS, $\eta_{mb} = 0$)")
    left.set_xlim(lim)
    left.set_ylim(-0.25, 0.8)
    left.axhline(0, color="0.6", lw=0.8)
    left.set_xlabel(r"$\theta_0$ of the final shape (Keller-Skalak, $\eta_{mb}=0$)")
    left.set_ylabel(r"measured $\langle\theta\rangle$ (rad)")
    left.legend(fontsize=7)
    right.set_xlabel(r"$\eta^*_{mb}$")
    right.set_ylabel(r"$X / X_c$ giving the measured $\theta$")
    right.set_ylim(-0.1, 1.8)
    right.legend(fontsize=6, loc="upper left", bbox_to_anchor=(1.02, 1.0))
    paper.save_figure(fig, png)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--plot-only", action="store_true", help="redraw from results/keller_skalak[_new].csv")
    parser.add_argument("--setup", choices=("new", "recorded"), default="new",
                        help="new (default): the new setup's runs; recorded: the committed runs of the recorded setup")
    a = parser.parse_args()
    path = paper.result_path("keller_skalak.csv", a)
    if a.plot_only:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    else:
        rows = sorted(measure(ITEMS[a.setup]), key=lambda r: (r["final_shape"], float(r["eta_mb_star"]),
                                                float(r["shear_rate_star"]), r["item"]))
        paper.write_csv(path, rows, COLUMNS)
    plot(rows, paper.figure_path("item3_keller_skalak.png", a), a.setup)
    for shape, v in summary(rows).items():
        print("%s: %d tank-treading runs (%d with X >= 0), median axis ratio %.2f, theta_0 = %.3f; %d above theta_0"
              " by > 2 standard errors; X / X_c = (%.3f +- %.3f) eta*_mb, so tumbling from eta*_mb = %.1f"
              % (shape, v["runs"], v["with_x"], v["axis_ratio"], v["theta0"], v["above_theta0"], v["slope"],
                 v["slope_error"], v["eta_critical"]))
        print("  free line: X / X_c = (%.3f +- %.3f) + (%.3f +- %.3f) eta*_mb, correlation %.2f"
              % (v["free_intercept"], v["free_intercept_error"], v["free_slope"], v["free_slope_error"],
                 v["correlation"]))


if __name__ == "__main__":
    main()
