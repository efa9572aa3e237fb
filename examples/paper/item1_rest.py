#!/usr/bin/env python3
"""Item 1 of the paper: at rest (V* = 0.59, kappa = 20 kT, 500 vertices) the discocyte is the stable shape
(asphericity about 0.2) and the prolate metastable (about 0.8), both made by ``builders.deflate``.

Each shape runs at rest without bias (``paper.equilibrium_task``: the membrane alone under Langevin friction);
the result is its mean asphericity with the standard error of 10 blocks, the range it visited (a metastable
prolate never reaches the discocyte's alpha), and the bending energy over 8 pi kappa. Whether the discocyte is
the stable one, i.e. has the lower free energy, is item 7's F(alpha).

Usage: examples/paper/item1_rest.py [--steps 200000] [--workers 2] [--plot-only]
Writes runs/item1/ (resumable) and results/rest_shapes.csv."""
import argparse
import os

import paper


def main():
    parser = paper.common_arguments(argparse.ArgumentParser(description=__doc__), seed=1, setup=False)
    parser.add_argument("--steps", type=int, default=200000, help="MD steps per shape (5 fs each)")
    a = parser.parse_args()
    from openmmvesicle import sweep
    points = [{"start_shape": s, "alpha0": 0.0, "stiffness": 0.0, "steps": a.steps, "sample_every": 100,
               "seed": a.seed} for s in ("discocyte", "prolate")]
    directory = os.path.join(paper.RUNS, "item1")
    rows = sweep.load_results(directory) if a.plot_only else paper.run_sweep(paper.equilibrium_task, points,
                                                                             "item1", a.workers, a.scheduler)
    for r in rows:
        r["shape_kept"] = "yes" if (float(r["alpha_max"]) < 0.5 if r["start_shape"] == "discocyte"
                                    else float(r["alpha_min"]) > 0.5) else "no"
        r["time_ps"] = int(r["steps"]) * paper.EQUILIBRIUM_STEP
    paper.write_csv(os.path.join(paper.RESULTS, "rest_shapes.csv"), rows,
                    ["start_shape", "alpha_mean", "alpha_error", "alpha_min", "alpha_max", "shape_kept",
                     "bending_over_8pi_kappa", "samples", "time_ps", "seed"])
    for r in rows:
        print(r["start_shape"], r["alpha_mean"], "+-", r["alpha_error"], "range", r["alpha_min"], r["alpha_max"],
              "kept" if r["shape_kept"] == "yes" else "changed")


if __name__ == "__main__":
    main()
