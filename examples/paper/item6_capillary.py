#!/usr/bin/env python3
"""Item 6 of the paper: capillary flow, R_cap = 8 a, eta*_mb = 3, the solvent driven by a body force at mean
velocity v_m. The fluid vesicle stays discoidal and off the axis at slow flow and turns prolate for
v_m tau / R_cap > 1.0; the RBC (mu R0^2 / kappa = 5.5) turns into a coaxial parachute for v_m tau / R_cap > 1.5.

Each run starts from the discocyte on the axis (``paper.capillary_task``); its shape over the last third is
classified by ``paper.classify_capillary`` from the principal axes against the flow and the distance off the
axis; ``onset_tau`` is when the first 2-tau stretch that is not a discocyte ends (the shape change can come
late). The transition velocity is the midpoint between the highest v_m that kept the discocyte and the lowest
that reached the new shape, its uncertainty half their distance (nan where seeds disagree at one velocity); across
seeds, ``results/capillary_threshold.csv`` counts per velocity the runs that left the disc within the run length
most runs reached (``counting_time``, ``left_disc``), so that continuing one run does not change the count.

The table and figure take the longest run of each point. A longer run continues a shorter one of the same
point from its checkpoint, e.g. ``--taus 30 --fluid 1.0 1.5 --rbc 1.5 2.0`` adds 20 tau to those runs.

Usage: examples/paper/item6_capillary.py [--taus 10] [--fluid V ...] [--rbc V ...] [--workers 2] [--plot-only]
Writes runs/item6/ (resumable), results/capillary.csv, results/capillary_threshold.csv and
figures/item6_capillary.png."""
import argparse
import math
import os

import numpy as np

import paper

FLUID = (0.5, 1.0, 1.5, 2.0)
RBC = (0.5, 1.0, 1.5, 2.0, 2.5)


def points(taus, seed, fluid=FLUID, rbc=RBC):
    return ([{"vesicle": "fluid", "vm_tau_over_rcap": v, "eta_mb_star": 3.0, "radius": 8.0, "taus": taus,
              "seed": seed} for v in fluid] +
            [{"vesicle": "rbc", "vm_tau_over_rcap": v, "eta_mb_star": 3.0, "radius": 8.0, "taus": taus,
              "seed": seed} for v in rbc])


def longest(rows):
    """One row per vesicle, velocity and seed: the longest run (a longer run continues the shorter one, see
    ``paper.continue_shorter``)."""
    best = {}
    for r in rows:
        key = (r["vesicle"], float(r["vm_tau_over_rcap"]), r["seed"])
        if key not in best or float(r["taus"]) > float(best[key]["taus"]):
            best[key] = r
    return list(best.values())


def onset(directory, row, window=2.0):
    """When the shape changed: the end (t / tau) of the first 2-tau stretch of the run's axes that
    ``paper.classify_capillary`` does not call a discocyte, or "" if none (the stretches start every 0.25 tau)."""
    axes = paper.reporters.read_rows(os.path.join(paper.point_folder(directory, row), "axes.csv"))
    if not axes:
        return ""
    t = np.array([float(r["t_over_tau"]) for r in axes])
    col = {name: np.array([float(r[name]) for r in axes])
           for name in ("asphericity", "long_axis_z", "short_axis_z", "off_axis")}
    for start in np.arange(0.0, t[-1] - window + 1e-9, 0.25):
        keep = (t >= start) & (t < start + window)
        if keep.sum() < 3:
            continue
        shape, _ = paper.classify_capillary(col["asphericity"][keep], col["long_axis_z"][keep],
                                            col["short_axis_z"][keep], col["off_axis"][keep],
                                            float(row["radius"]) if "radius" in row else 8.0)
        if shape != "discocyte":
            return round(float(start + window), 2)
    return ""


def transition(rows, kind, new):
    sel = [r for r in rows if r["vesicle"] == kind]
    kept = [float(r["vm_tau_over_rcap"]) for r in sel if r["final_shape"] == "discocyte"]
    turned = [float(r["vm_tau_over_rcap"]) for r in sel if r["final_shape"] == new]
    return paper.bracket(kept, turned)


def counting_time(rows, kind):
    """The time (tau) within which :func:`left_disc` counts the runs of ``kind``: the run length (``taus``) that
    most of them have (the longest of those tied), so that one run continued beyond it neither changes the
    window nor drops the others."""
    lengths = [float(r["taus"]) for r in rows if r["vesicle"] == kind]
    return max(set(lengths), key=lambda x: (lengths.count(x), x))


def left_disc(rows, kind, within):
    """The runs of ``kind`` that left the discocyte within ``within`` tau (their ``onset_tau`` no later), per
    velocity and across seeds: ``paper.binomial_threshold`` of them keyed on v_m tau / R_cap. A run shorter than
    ``within`` counts only if it left the disc before it ended (else its outcome is not known)."""
    counted = []
    for r in rows:
        if r["vesicle"] != kind:
            continue
        turned = r["onset_tau"] != "" and float(r["onset_tau"]) <= within
        if turned or float(r["taus_simulated"]) >= within - 0.1:
            counted.append(dict(r, turned=int(turned)))
    return paper.binomial_threshold(counted, key="vm_tau_over_rcap")


def plot(rows, png):
    plt = paper.pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(5, 5), sharex=True)
    seeds = sorted({int(r["seed"]) for r in rows})
    for kind, colour in (("fluid", "tab:blue"), ("rbc", "tab:red")):
        for seed, style in zip(seeds, ("o-", "s--", "^:", "v-.")):
            sel = sorted((r for r in rows if r["vesicle"] == kind and int(r["seed"]) == seed),
                         key=lambda r: float(r["vm_tau_over_rcap"]))
            if not sel:
                continue
            v = [float(r["vm_tau_over_rcap"]) for r in sel]
            hollow = "none" if seed != seeds[0] else colour
            top.plot(v, [float(r["asphericity_mean"]) for r in sel], style, color=colour, mfc=hollow,
                     label="%s, seed %d" % (kind, seed) if len(seeds) > 1 else kind)
            bottom.plot(v, [float(r["off_axis"]) for r in sel], style, color=colour, mfc=hollow)
            for x, r in zip(v, sel):
                top.annotate(r["final_shape"][:4], (x, float(r["asphericity_mean"])), fontsize=7)
    top.set_ylabel(r"$\langle\alpha\rangle$ (last third)")
    top.set_ylim(0, 1)
    top.legend(fontsize=8)
    bottom.set_ylabel(r"off axis / $R_{cap}$")
    bottom.set_xlabel(r"$v_m \tau / R_{cap}$")
    paper.save_figure(fig, png)


def main():
    # One setup: SETUP (--setup) is the shear runs' orientation and box.
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), taus=10.0, setup=False)
    parser.add_argument("--fluid", type=float, nargs="*", default=FLUID,
                        help="v_m tau / R_cap of the fluid vesicle's runs (default %s)" % (FLUID,))
    parser.add_argument("--rbc", type=float, nargs="*", default=RBC,
                        help="v_m tau / R_cap of the RBC's runs (default %s)" % (RBC,))
    a = parser.parse_args()
    rows = paper.rows_of(paper.capillary_task, points(a.taus, a.seed, a.fluid, a.rbc), "item6", a)
    rows = sorted(longest(rows), key=lambda r: (r["vesicle"], float(r["vm_tau_over_rcap"]), int(r["seed"])))
    for r in rows:
        r["onset_tau"] = onset(os.path.join(paper.RUNS, "item6"), r)
    paper.write_csv(os.path.join(paper.RESULTS, "capillary.csv"), rows,
                    ["vesicle", "vm_tau_over_rcap", "eta_mb_star", "final_shape", "off_axis", "asphericity_mean",
                     "long_axis_z", "short_axis_z", "onset_tau", "taus", "taus_simulated", "seed"])
    plot(rows, os.path.join(paper.FIGURES, "item6_capillary.png"))
    for r in rows:
        print(r["vesicle"], r["vm_tau_over_rcap"], r["final_shape"], r["off_axis"], r["asphericity_mean"])
    for kind, new in (("fluid", "prolate"), ("rbc", "parachute")):
        g, dg = transition(rows, kind, new)
        why = " (both outcomes at one velocity, or one missing)" if math.isnan(g) else ""
        print("%s -> %s at v_m tau / R_cap = %.3g +- %.2g%s" % (kind, new, g, dg, why))
    table = []
    for kind in ("fluid", "rbc"):
        within = counting_time(rows, kind)
        counts, crossing, error = left_disc(rows, kind, within)
        for v, k, n, p, e in counts:
            table.append({"vesicle": kind, "vm_tau_over_rcap": v, "within_taus": within, "left_disc": k, "runs": n,
                          "fraction": round(p, 3), "error": round(e, 3)})
        print("%s left the disc within %g tau: %s; half of the runs at v_m tau / R_cap = %.3g +- %.2g" % (
            kind, within, ", ".join("%g: %d of %d" % (v, k, n) for v, k, n, _, _ in counts), crossing, error))
    paper.write_csv(os.path.join(paper.RESULTS, "capillary_threshold.csv"), table,
                    ["vesicle", "vm_tau_over_rcap", "within_taus", "left_disc", "runs", "fraction", "error"])


if __name__ == "__main__":
    main()
