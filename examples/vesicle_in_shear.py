#!/usr/bin/env python3
"""A V* = 0.59 vesicle in Lees-Edwards shear (docs/model.md sections 3-7): alpha, theta, rotation, V*, area and
volume errors and the solvent inside to a CSV, alpha(t) and theta(t) to a PNG, and tank-treading or tumbling. The
deflated vesicle is made once (a Langevin deflation without solvent) and cached in the working directory, unless
--vesicle gives one (examples/paper/data/vesicle_discocyte.npz is ready). Usage:
examples/vesicle_in_shear.py --shear 0.5 --taus 2 [--output DIR/PREFIX]"""
import argparse
import json
import time

from openmmvesicle import plots, runs

parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
parser.add_argument("--shear", type=float, default=0.5, help="reduced shear rate gamma* (default 0.5)")
parser.add_argument("--taus", type=float, default=2.0, help="simulated time in units of tau (default 2)")
parser.add_argument("--eta-mb", type=float, default=None, help="reduced membrane viscosity (openmmvesicle.calibration)")
parser.add_argument("--flip-rate", type=float, default=30.0, help="flip attempts per bond per ps (default 30)")
parser.add_argument("--shape", choices=["discocyte", "prolate"], default="discocyte")
parser.add_argument("--vesicle", default=None, help="a prepared vesicle (npz) instead of the cached one")
parser.add_argument("--output", default=None, help="prefix of the CSV and PNG (default shear_<gamma*>)")
parser.add_argument("--mesh-every", type=int, default=None, help="VTK frames (.vtp, .pvd) every this many steps")
parser.add_argument("--platform", default="CPU")
parser.add_argument("--threads", type=int, default=None)
parser.add_argument("--seed", type=int, default=3)
a = parser.parse_args()
simulation = runs.shear(a.shear, taus=a.taus, eta_mb_star=a.eta_mb, flip_rate=a.flip_rate, shape=a.shape, vesicle=a.vesicle,
                 output=a.output, platform=a.platform, threads=a.threads, seed=a.seed, mesh_every=a.mesh_every)
start = time.time()
simulation.step(simulation.steps)  # an openmm.app.Simulation with the reporters in place
plots.shape_and_angle(simulation.csv, simulation.csv[:-4] + ".png", title="gamma* = %g" % a.shear)
print(json.dumps(dict(simulation.summary(), parameters=simulation.parameters,
                      seconds_per_tau=(time.time() - start) / a.taus), indent=1))
