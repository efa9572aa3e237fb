#!/usr/bin/env python3
"""The cost of a membrane in the MPCD solvent: time per collision interval with and without a vesicle.

All runs share one box, one solvent (density n = 10, alpha = 130 degrees, h = 0.1 ps, dt = h/20, shear,
thermostat on) and one platform, and are measured one after the other in the same process:

- solvent at rest and solvent only (in shear): the System holds one massless particle;
- coupled: a spherical vesicle of N vertices (mean bond 1 nm, kappa = 20 kT, tether, area and volume
  constraints, bond flips at --flip-rate attempts per bond per ps, once per collision interval);
- membrane alone: the same vesicle with no solvent (density 0), so only its MD steps, flips and collisions among
  its own vertices: what the coupled step would cost if the coupling to the solvent cost nothing.

Prints the times per collision interval, the coupled-to-solvent ratio (to the solvent in shear, and to the solvent
at rest), the floor (solvent + membrane alone) / solvent that no coupling can beat, the membrane's extra cost per vertex and the particle updates per second of the
solvent-only run (solvent particles x collisions / s).

    PYTHONPATH=build/lib/python3/dist-packages /usr/bin/python3 benchmarks/coupled_step.py --vertices 642
"""
import argparse
import math
import time

import numpy as np
import openmm

import openmmvesicle as ov
from openmmvesicle import builders

KT = 1.0
H = 0.1


def make_context(box, vertices, shear_rate, threads, platform, flip_rate, seed, vesicle=None, tolerance=0.0,
                 mass=1.0, steps=20, density=10):
    if vesicle is None:
        system = openmm.System()
        system.setDefaultPeriodicBoxVectors(*(openmm.Vec3(*(box[i] if j == i else 0 for j in range(3)))
                                              for i in range(3)))
        system.addParticle(0.0)
        positions = np.array([box]) / 2
    else:
        x, t = vesicle
        system, positions, force = builders.vesicle_system(x, t, box, mass=mass, kT=KT, kappa=20.0,
                                                           flips=(flip_rate * H, steps))
        force.setBondFlipSeed(seed)
    integrator = ov.MPCDIntegrator(KT, H, math.radians(130), H / steps)
    integrator.setSolventDensity(density)
    integrator.setShearRate(shear_rate)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(seed)
    integrator.setStepEnergyTolerance(tolerance * KT)
    plat = openmm.Platform.getPlatformByName(platform)
    props = {"Threads": str(threads)} if platform == "CPU" else {}
    context = openmm.Context(system, integrator, plat, props)
    context.setPositions(positions)
    context.setVelocitiesToTemperature(KT / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
        openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), seed)
    return context, integrator


def time_per_interval(integrator, warmup, intervals):
    steps = integrator.getStepsPerCollision()
    integrator.step(warmup * steps)
    h0 = integrator.getNumSubdividedSteps()
    start = time.perf_counter()
    integrator.step(intervals * steps)
    elapsed = time.perf_counter() - start
    return elapsed / intervals, (integrator.getNumSubdividedSteps() - h0) / (intervals * steps)


def shapes_of(args):
    """The vesicles to time: the prepared one of --vesicle, else a sphere per --vertices."""
    if args.vesicle:
        from openmmvesicle import io
        x, t, _ = io.load_vesicle(args.vesicle)
        return [(builders.align(x), t)]
    return [builders.sphere(n) for n in args.vertices]


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--vertices", type=int, nargs="+", default=[642])
    p.add_argument("--box", type=float, nargs=3, default=(36, 16, 24), help="nm (default 36 16 24)")
    p.add_argument("--shear", type=float, default=0.5, help="reduced shear rate (tau = 80.6 ps)")
    p.add_argument("--flip-rate", type=float, default=30.0, help="flip attempts per bond per ps")
    p.add_argument("--intervals", type=int, default=40, help="collision intervals timed (after 5 of warm-up)")
    p.add_argument("--platform", default="CPU")
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--seed", type=int, default=5)
    p.add_argument("--energy-tolerance", type=float, default=0.0,
                   help="MPCDIntegrator.setStepEnergyTolerance in kT (default 0: the integrator's default)")
    p.add_argument("--vesicle", default=None,
                   help="a prepared vesicle (openmmvesicle.io npz, e.g. the V* = 0.59 discocyte of examples/vesicle_in_shear.py) "
                        "instead of spheres")
    p.add_argument("--mass", type=float, default=1.0, help="vertex mass in amu (default 1, the solvent's)")
    p.add_argument("--steps", type=int, default=20, help="MD steps per collision interval (default 20: dt = h/20)")
    p.add_argument("--coupled-only", action="store_true",
                   help="time only the vesicle in the solvent (no solvent-only and membrane-alone runs): for "
                        "alternating two builds or switches quickly")
    args = p.parse_args()
    box = tuple(args.box)
    rate = args.shear / 80.6
    if args.coupled_only:
        for x, t in shapes_of(args):
            ctx, integ = make_context(box, len(x), rate, args.threads, args.platform, args.flip_rate, args.seed, (x, t),
                                      args.energy_tolerance, args.mass, args.steps)
            coupled, halvings = time_per_interval(integ, 5, args.intervals)
            print("%5d vertices in the solvent, %s %d thread(s): %.2f ms per collision interval, %.2f halvings per MD "
                  "step" % (len(x), args.platform, args.threads, 1e3 * coupled, halvings), flush=True)
            del ctx, integ
        return
    ctx, integ = make_context(box, 0, 0.0, args.threads, args.platform, args.flip_rate, args.seed, steps=args.steps)
    n_solvent = integ.getNumSolventParticles()
    rest_time, _ = time_per_interval(integ, 5, args.intervals)
    del ctx, integ
    ctx, integ = make_context(box, 0, rate, args.threads, args.platform, args.flip_rate, args.seed, steps=args.steps)
    solvent_time, _ = time_per_interval(integ, 5, args.intervals)
    del ctx, integ
    print("box %s nm, %d solvent particles, %s %d thread(s), shear* %g" % (
        box, n_solvent, args.platform, args.threads, args.shear))
    print("solvent at rest: %.2f ms per collision interval (%.3g particle updates/s)" % (
        1e3 * rest_time, n_solvent / rest_time))
    print("solvent only: %.2f ms per collision interval (%.3g particle updates/s; in shear, %.2f times at rest)" % (
        1e3 * solvent_time, n_solvent / solvent_time, solvent_time / rest_time))
    for x, t in shapes_of(args):
        n = len(x)
        ctx, integ = make_context(box, n, rate, args.threads, args.platform, args.flip_rate, args.seed, (x, t),
                                  args.energy_tolerance, args.mass, args.steps)
        coupled, halvings = time_per_interval(integ, 5, args.intervals)
        del ctx, integ
        ctx, integ = make_context(box, n, rate, args.threads, args.platform, args.flip_rate, args.seed, (x, t),
                                  args.energy_tolerance, args.mass, args.steps, density=0)
        alone, _ = time_per_interval(integ, 5, args.intervals)
        del ctx, integ
        print("%5d vertices: %.2f ms per collision interval (%.0f s per tau of 806 intervals), ratio %.2f, %.2f to the "
              "solvent at rest, membrane %.1f us per vertex per interval, %.2f halvings per MD step" % (
                  n, 1e3 * coupled, 806 * coupled, coupled / solvent_time, coupled / rest_time,
                  1e6 * (coupled - solvent_time) / n, halvings))
        print("       membrane alone (no solvent): %.2f ms per collision interval; floor (solvent + membrane alone) / "
              "solvent %.2f; the coupling to the solvent %.2f ms (%.2f times the solvent)" % (
                  1e3 * alone, (solvent_time + alone) / solvent_time, 1e3 * (coupled - solvent_time - alone),
                  (coupled - solvent_time - alone) / solvent_time), flush=True)


if __name__ == "__main__":
    main()
