#!/usr/bin/env python3
"""Item 5 of the paper: the phases over gamma* and eta*_mb from both starting shapes: (i) tank-treading
discocyte, (ii) tank-treading prolate, (iii) tumbling prolate, (iv) tumbling with shape oscillations, and the
transitions between them (docs/model.md section 7).

Runs the grid below, or the part of it that --etas, --rates and --shapes choose (points already run with the
same seed, by items 2-4 or earlier, are taken from results/shear_phases.csv, not run again),
merges its finished runs into results/shear_phases.csv (with --plot-only, those finished so far) and draws
every row of results/shear_phases.csv with ``plots.phase_diagram``, one panel per starting shape.

Usage: examples/paper/item5_phase_diagram.py [--taus 10] [--workers 2] [--seed 3] [--etas 1.62] [--rates 2.0 2.5]
[--shapes prolate] [--plot-only]
Writes runs/item5/ (resumable), the rows of results/shear_phases.csv and figures/item5_phase_diagram.png."""
import argparse
import csv
import json
import math
import os

import paper
from openmmvesicle import plots

RATES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)
ETAS = (0.4, 1.0, 1.62, 2.4, 3.0)


def phase(row):
    """The paper's phase of a row: (i)-(iv), from its motion and final shape; "osc-tt" for shape oscillations
    without tumbling (not one of the paper's phases), "?" where the motion is undetermined."""
    m, s = row["motion"], row["final_shape"]
    if s == "oscillating":
        return "iv" if m == "tumbling" else "osc-tt"
    if m == "tumbling":
        return "iii"
    if m == "tank-treading":
        return "i" if s == "discocyte" else "ii"
    return "?"


def existing(args):
    path = paper.result_path("shear_phases.csv", args)
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def points(taus, seed, args):
    """The grid's points (args.etas x args.rates x args.shapes) not yet in the table with this seed."""
    have = {(round(float(r["eta_mb_star"]), 3), round(float(r["shear_rate_star"]), 3), r["start_shape"], int(r["seed"]))
            for r in existing(args)}
    return [paper.shear_point(e, g, s, taus, seed, args.setup)
            for s in args.shapes for e in args.etas for g in args.rates if (e, g, s, seed) not in have]


def main():
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), taus=10.0)
    parser.add_argument("--etas", type=float, nargs="+", default=list(ETAS), help="eta*_mb of the grid")
    parser.add_argument("--rates", type=float, nargs="+", default=list(RATES), help="gamma* of the grid")
    parser.add_argument("--shapes", nargs="+", choices=("discocyte", "prolate"), default=["discocyte", "prolate"],
                        help="the starting shapes")
    a = parser.parse_args()
    # The grid's finished runs (with --plot-only those already there) into results/shear_phases.csv.
    paper.update_shear_phases(paper.rows_of(paper.shear_task, points(a.taus, a.seed, a), "item5", a), "5", a)
    rows = existing(a)
    if not rows:
        raise SystemExit("item5: results/shear_phases.csv has no rows yet")
    # Marker = motion, colour = final shape: (i) blue o, (ii) red o, (iii) x, (iv) purple x.
    plots.phase_diagram(rows, paper.figure_path("item5_phase_diagram.png", a), panels="start_shape")
    counts = {}
    for r in rows:
        counts[phase(r)] = counts.get(phase(r), 0) + 1
    print("rows:", len(rows), "phases:", counts)
    print("prolate over the last third:")
    print_thresholds(rows)
    print("a prolate at any time within the run (this sweep's runs):")
    print_thresholds(reached_prolate(os.path.join(paper.RUNS, "item5" + paper.suffix(a))), "reached a prolate")
    for ever, what in ((False, "tumble at the end"), (True, "tumbled at some time")):
        print("from the prolate, the runs that %s, against eta*_mb:" % what)
        for rate, table, crossing, error in tumbling_boundaries(rows, ever):
            print("gamma* = %g: %s; half of them at eta*_mb = %.3g +- %.2g" % (
                rate, ", ".join("%g: %d of %d" % (e, k, n) for e, k, n, _, _ in table), crossing, error))


def thresholds(rows):
    """Per eta*_mb with more than one seed from the discocyte: (eta*_mb, the table of paper.binomial_threshold:
    per rate (rate, seeds whose final shape is the prolate, seeds, fraction, Agresti-Coull error), the rate at
    which the fraction crosses 1/2, its error: the half spacing of the bracketing rates)."""
    disc = [r for r in rows if r["start_shape"] == "discocyte"]
    out = []
    for eta in sorted({float(r["eta_mb_star"]) for r in disc}):
        mine = [dict(r, turned=int(r["final_shape"] == "prolate")) for r in disc if float(r["eta_mb_star"]) == eta]
        if len({int(r["seed"]) for r in mine}) > 1:
            out.append((eta,) + paper.binomial_threshold(mine))
    return out


def tumbling_boundaries(rows, ever=False):
    """From the prolate, per gamma* with runs at more than one eta*_mb, at least one of them with several seeds:
    (gamma*, the table of paper.binomial_threshold over eta*_mb of the runs that tumble at the end (motion
    "tumbling"; with ``ever``: that tumbled at any time, "tumbled" = 1, the rows without that column left out),
    the eta*_mb at which half of them do, its error: the half spacing of the bracketing eta*_mb)."""
    prolate = [r for r in rows if r["start_shape"] == "prolate" and (not ever or r.get("tumbled", "") != "")]
    out = []
    for rate in sorted({float(r["shear_rate_star"]) for r in prolate}):
        mine = [dict(r, turned=int(r["tumbled"]) if ever else int(r["motion"] == "tumbling"))
                for r in prolate if float(r["shear_rate_star"]) == rate]
        etas = {float(r["eta_mb_star"]) for r in mine}
        if len(etas) > 1 and len(mine) > len(etas):
            out.append((rate,) + paper.binomial_threshold(mine, key="eta_mb_star"))
    return out


def print_thresholds(rows, label="prolate"):
    """Print :func:`thresholds`."""
    for eta, table, crossing, error in thresholds(rows):
        print("eta*_mb = %g, from the discocyte: %s; threshold gamma* = %.3g +- %.2g" % (
            eta, ", ".join("%g: %d of %d %s" % (g, k, n, label) for g, k, n, _, _ in table), crossing, error))


def reached_prolate(directory):
    """The discocyte's runs of sweep ``directory`` (runs/item5...) with final_shape replaced by whether the shape
    reached a prolate at any time within the run (``paper.prolate_onset``: alpha above 0.5 for 1 tau), so that
    :func:`thresholds` counts the runs that turned even if their prolate tumbled back through a discocyte (as at
    high eta*_mb) before the run ended."""
    out = []
    for r in paper.sweep.load_results(directory) if os.path.isdir(directory) else []:
        point = json.loads(r["point"])
        if point["start_shape"] != "discocyte":
            continue
        t, alpha, _ = paper.trace(os.path.join(paper.point_folder(directory, r), "trace.csv"))
        turned = not math.isnan(paper.prolate_onset(t, alpha))
        out.append(dict(r, final_shape="prolate" if turned else "discocyte"))
    return out


if __name__ == "__main__":
    main()
