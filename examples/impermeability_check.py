#!/usr/bin/env python3
"""Track which solvent particles are inside a fluid vesicle at rest over a long run (docs/model.md section 4).

A 162-vertex vesicle (bonds about 1 nm, kappa = 20 kBT, tethers, area and volume constraints, bond flips) in a
10^3 nm^3 box of solvent at n = 10, h = 0.1 ps, dt = h/20, thermostat on. The side of every solvent particle
(winding number of the membrane, openmmvesicle.analysis.inside; the solvent comes back in a stable order) must
never change: one particle leaking in and another out would leave a count unchanged, not the sides.

    PYTHONPATH=<prefix>/lib/python3/dist-packages /usr/bin/python3 examples/impermeability_check.py --steps 100000
"""
import argparse
import math
import time

import numpy as np
import openmm

import openmmvesicle as ov
from openmmvesicle import analysis, builders, mesh


def vesicle_at_rest(seed, platform="CPU", flips=(0.5, 20)):
    """The 162-vertex vesicle in its solvent box: (context, integrator, force)."""
    v, t = mesh.icosphere(2)
    system, x, force = builders.vesicle_system(v * 3.3, t, (10, 10, 10), flips=flips)
    force.setBondFlipSeed(seed)
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(seed)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName(platform))
    context.setPositions(x)
    context.setVelocitiesToTemperature(1.0 / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
        openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), seed)
    return context, integrator, force


def inside_now(context, integrator, force):
    """Which solvent particles are inside the membrane now (boolean array in the solvent's order)."""
    x = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
    box = context.getState().getPeriodicBoxVectors(asNumpy=True).value_in_unit(openmm.unit.nanometer).diagonal()
    return analysis.inside(integrator.getSolventPositions(), x, force.getTrianglesInContext(context), box)


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=100000)
    parser.add_argument("--check", type=int, default=5000, help="steps between counts")
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--platform", default="CPU")
    args = parser.parse_args()
    context, integrator, force = vesicle_at_rest(args.seed, args.platform)
    first = inside_now(context, integrator, force)
    start = time.time()
    done, changes = 0, 0
    while done < args.steps:
        chunk = min(args.check, args.steps - done)
        integrator.step(chunk)
        done += chunk
        now = inside_now(context, integrator, force)
        moved = int((now != first).sum())
        changes += moved > 0
        print("%7d steps: %d inside (start %d), %d changed sides, %d flips accepted, %d bounces" % (
            done, now.sum(), first.sum(), moved, force.getBondFlipStatistics(context)[1],
            integrator.getNumMembraneBounces()), flush=True)
    print("%d steps in %.0f s; particles changed sides in %d of %d checks" % (done, time.time() - start, changes,
                                                                             math.ceil(done / args.check)))


if __name__ == "__main__":
    main()
