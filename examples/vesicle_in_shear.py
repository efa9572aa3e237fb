#!/usr/bin/env python3
"""A fluid vesicle at V* = 0.59 in Lees-Edwards simple shear at the paper's parameters (physics.md 3-7).

n = 10, alpha = 130 degrees, h = 0.1 ps, dt = h/20, kappa = 20 kBT (kBT = 1 kJ/mol), about 500 vertices
(R0 = 5.7 nm); the membrane is made fluid by bond flips (many attempts: membrane viscosity near 0) and the
solvent cannot cross it. The reduced shear rate is gamma* = gamma tau with tau = eta0 R0^3 / kappa (80.6 ps).
Records the asphericity alpha(t) and the inclination angle theta(t) (flow x, gradient z) to a CSV file and says
whether the vesicle tank-treads or tumbles.

    PYTHONPATH=<prefix>/lib/python3/dist-packages /usr/bin/python3 examples/vesicle_in_shear.py --shear 0.5 --taus 2

The deflated vesicle is made once (builders.deflate, about 1.5 minutes) and kept in --vesicle (npz).
"""
import argparse
import math
import os
import time

import numpy as np
import openmm

import openmmvesicle as ov
from openmmvesicle import analysis, builders, flows, io, mesh

KT = 1.0


def prepared_vesicle(path, vertices):
    if os.path.exists(path):
        x, t, meta = io.load_vesicle(path)
        return x, t
    v, t = builders.sphere(vertices)
    print("deflating a %d-vertex sphere to V* = 0.59 ..." % vertices, flush=True)
    x, t = builders.deflate(v, t, 0.59, steps=20000, hold=20000, seed=1)
    io.save_vesicle(path, x, t, reduced_volume=0.59)
    return x, t


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shear", type=float, default=0.5, help="reduced shear rate gamma* (default 0.5)")
    parser.add_argument("--taus", type=float, default=2.0, help="simulated time in units of tau (default 2)")
    parser.add_argument("--vertices", type=int, default=500)
    parser.add_argument("--vesicle", default="vesicle_v059.npz", help="prepared vesicle file")
    parser.add_argument("--box", type=float, nargs=3, default=(24, 16, 20), help="box edges (nm), flow x, gradient z")
    parser.add_argument("--output", default=None, help="CSV file of t/tau, alpha, theta (default shear_<g>.csv)")
    parser.add_argument("--platform", default="CPU")
    args = parser.parse_args()

    x, t = prepared_vesicle(args.vesicle, args.vertices)
    area = mesh.area(x, t)
    r0 = analysis.equivalent_radius(area)
    eta0 = flows.srd_viscosity(10, KT, 1.0, 0.1, math.radians(130))[2]
    tau = eta0 * r0 ** 3 / (20.0 * KT)
    rate = args.shear / tau
    box = np.array(args.box)
    system = openmm.System()
    system.setDefaultPeriodicBoxVectors(openmm.Vec3(box[0], 0, 0), openmm.Vec3(0, box[1], 0), openmm.Vec3(0, 0, box[2]))
    for _ in x:
        system.addParticle(1.0)
    x = x - x.mean(axis=0) + box / 2
    force = builders.membrane_force(t, kT=KT, kappa=20.0, area=area, volume=mesh.volume(x, t), flips=(1.0, 10))
    force.setBondFlipSeed(2)
    system.addForce(force)
    integrator = ov.MPCDIntegrator(KT, 0.1, math.radians(130), 0.005)
    integrator.setSolventDensity(10)
    integrator.setShearRate(rate)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(3)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName(args.platform))
    context.setPositions(x)
    context.setVelocitiesToTemperature(KT / 0.0083144626, 4)
    print("R0 = %.2f nm, tau = %.1f ps, gamma* = %.2f (rate %.5f/ps), %d vertices, %d solvent particles" % (
        r0, tau, args.shear, rate, len(x), integrator.getNumSolventParticles()), flush=True)

    output = args.output or "shear_%g.csv" % args.shear
    times, angles, alphas = [], [], []
    steps_per_sample = int(round(0.05 * tau / 0.005))
    samples = int(round(args.taus / 0.05))
    start = time.time()
    with open(output, "w") as out:
        out.write("t_over_tau,asphericity,inclination,reduced_volume,area_error\n")
        for k in range(samples + 1):
            if k:
                integrator.step(steps_per_sample)
            p = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
            m = force.getMeasurements(context)
            a, theta = analysis.asphericity(p), analysis.inclination_angle(p)
            times.append(k * 0.05)
            alphas.append(a)
            angles.append(theta)
            out.write("%.3f,%.4f,%.4f,%.4f,%.5f\n" % (k * 0.05, a, theta, analysis.reduced_volume(m.area, m.volume),
                                                      m.area / area - 1))
            if k % 4 == 0:
                print("t = %.2f tau: asphericity %.3f, theta %+.2f rad, V* %.3f (%.0f s)" % (
                    k * 0.05, a, theta, analysis.reduced_volume(m.area, m.volume), time.time() - start), flush=True)
    elapsed = time.time() - start
    print("motion: %s; %.1f s of wall time per tau on %s; %d steps subdivided, %d membrane bounces" % (
        analysis.classify_motion(np.array(times), np.array(angles)), elapsed / args.taus, args.platform,
        integrator.getNumSubdividedSteps(), integrator.getNumMembraneBounces()))


if __name__ == "__main__":
    main()
