#!/usr/bin/env python3
"""Fingerprints of short trajectories, to show that a change of the code leaves the physics bit for bit the same.

For a flipping 500-vertex V* = 0.59 discocyte in Lees-Edwards shear (gamma* = 1) and in a capillary (v_m tau / R =
1), as ``openmmvesicle.runs`` sets them up, runs ``--steps`` MD steps on each platform and thread count and prints
one line per run: the MD5 of the vertices' positions and velocities, the solvent's positions and velocities and the
triangles, bit for bit. Run it with two builds and compare the lines (they must be the same, and the same on every
platform and thread count).

    PYTHONPATH=build/lib/python3/dist-packages /usr/bin/python3 scripts/trajectory_hash.py [--steps 300]
"""
import argparse
import hashlib
import os
import sys
import tempfile

import numpy as np
import openmm

HERE = os.path.dirname(os.path.abspath(__file__))
VESICLE = os.path.join(HERE, "..", "examples", "paper", "data", "vesicle_discocyte.npz")


def fingerprint(run):
    state = run.context.getState(getPositions=True, getVelocities=True)
    h = hashlib.md5()
    for a in (state.getPositions(asNumpy=True)._value, state.getVelocities(asNumpy=True)._value,
              run.integrator.getSolventPositions(), run.integrator.getSolventVelocities()):
        h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    h.update(np.asarray(run.force.getTrianglesInContext(run.context), dtype=np.int64).tobytes())
    return h.hexdigest()


def main():
    from openmmvesicle import runs
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--cases", nargs="+", default=["shear", "capillary"])
    p.add_argument("--platforms", nargs="+", default=["Reference/1", "CPU/1", "CPU/2"])
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases:
            for spec in args.platforms:
                platform, threads = spec.split("/")
                out = os.path.join(tmp, "%s_%s_%s" % (case, platform, threads))
                # Fixed setups (not the functions' defaults, which may change), so that fingerprints compare.
                if case == "shear":
                    run = runs.shear(1.0, taus=1.0, vesicle=VESICLE, output=out, platform=platform,
                                     threads=int(threads), seed=7, box=(36, 16, 24), symmetry_axis="vorticity")
                else:
                    run = runs.capillary(1.0, taus=1.0, vesicle=VESICLE, output=out, platform=platform,
                                         threads=int(threads), seed=7)
                run.reporters.clear()
                run.step(args.steps)
                print("%-9s %-9s %s threads: %s" % (case, platform, threads, fingerprint(run)), flush=True)
                del run


if __name__ == "__main__":
    sys.exit(main())
