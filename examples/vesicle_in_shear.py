#!/usr/bin/env python3
"""A fluid vesicle at V* = 0.59 in Lees-Edwards simple shear at the paper's parameters (physics.md 3-7).

n = 10, alpha = 130 degrees, h = 0.1 ps, dt = h/20, kappa = 20 kBT (kBT = 1 kJ/mol), about 500 vertices
(R0 = 5.7 nm); the membrane is made fluid by bond flips (--flip-rate attempts per bond per ps; many: membrane
viscosity near 0) and the solvent cannot cross it. The reduced shear rate is gamma* = gamma tau with
tau = eta0 R0^3 / kappa (about 80 ps). The vesicle starts with its long axis along the flow (x) and its
shortest axis along the vorticity (y). Records t/tau, the asphericity alpha(t), the inclination angle theta(t)
(flow x, gradient z), the membrane's rotation rate (tank-treading), V*, the area and volume errors and the
solvent count inside to a CSV file, and says whether the vesicle tank-treads or tumbles.

    PYTHONPATH=<prefix>/lib/python3/dist-packages /usr/bin/python3 examples/vesicle_in_shear.py --shear 0.5 --taus 2

The deflated vesicle is made once (builders.deflate, 20000 + 20000 Langevin steps, about 1.5 minutes) and
kept in --vesicle (npz); --shape prolate starts from the metastable prolate instead of the discocyte.
"""
import argparse
import math
import os
import time

import numpy as np
import openmm

import openmmvesicle as ov
from openmmvesicle import analysis, builders, calibration, flows, io, mesh

KT = 1.0
DT = 0.005


def prepared_vesicle(path, vertices, shape):
    """The deflated vesicle (positions, triangles), made once and kept in the file ``path``."""
    if os.path.exists(path):
        x, t, meta = io.load_vesicle(path)
        return x, t
    v, t = builders.sphere(vertices)
    print("deflating a %d-vertex sphere to a V* = 0.59 %s ..." % (vertices, shape), flush=True)
    x, t = builders.deflate(v, t, 0.59, steps=20000, hold=20000, seed=1, shape=shape)
    io.save_vesicle(path, x, t, reduced_volume=0.59, shape=shape)
    return x, t


def _eta_star(flip_rate, eta0, r0):
    """The calibrated eta*_mb of a flip rate, as text ('outside the calibration' if it is)."""
    try:
        return "%.3f" % calibration.membrane_viscosity(flip_rate, eta0, r0)
    except ValueError:
        return "outside the calibration"


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--shear", type=float, default=0.5, help="reduced shear rate gamma* (default 0.5)")
    parser.add_argument("--taus", type=float, default=2.0, help="simulated time in units of tau (default 2)")
    parser.add_argument("--vertices", type=int, default=500)
    parser.add_argument("--shape", choices=["discocyte", "prolate"], default="discocyte")
    parser.add_argument("--vesicle", default=None, help="prepared vesicle file (default vesicle_<shape>_v059.npz)")
    parser.add_argument("--flip-rate", type=float, default=30.0,
                        help="bond-flip attempts per bond per ps (default 30: the least viscous calibrated membrane, "
                             "see openmmvesicle.calibration)")
    parser.add_argument("--eta-mb", type=float, default=None,
                        help="reduced membrane viscosity eta*_mb instead of --flip-rate (openmmvesicle.calibration)")
    parser.add_argument("--box", type=float, nargs=3, default=(36, 16, 24),
                        help="box edges (nm), flow x, gradient z (default 36 16 24: a prolate at V* = 0.59 is about "
                             "4.5 R0 = 26 nm long)")
    parser.add_argument("--output", default=None, help="CSV file (default shear_<gamma*>.csv)")
    parser.add_argument("--platform", default="CPU")
    parser.add_argument("--threads", default=None, help="CPU platform threads (default: OpenMM's choice)")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()

    x, t = prepared_vesicle(args.vesicle or "vesicle_%s_v059.npz" % args.shape, args.vertices, args.shape)
    area, volume = mesh.area(x, t), mesh.volume(x, t)
    r0 = analysis.equivalent_radius(area)
    eta0 = flows.srd_viscosity(10, KT, 1.0, 0.1, math.radians(130))[2]
    tau = eta0 * r0 ** 3 / (20.0 * KT)
    rate = args.shear / tau
    if args.eta_mb is not None:
        args.flip_rate = calibration.flip_rate(args.eta_mb, eta0, r0)
    # Flips once per collision interval (20 steps), as many attempts per bond as the rate asks for: at the
    # interval's start the solvent near the membrane is where the flips' veto needs it, at no cost.
    interval = int(round(0.1 / DT))
    system, x, force = builders.vesicle_system(builders.align(x), t, args.box, kT=KT, kappa=20.0,
                                               flips=(args.flip_rate * interval * DT, interval))
    force.setBondFlipSeed(args.seed)
    integrator = ov.MPCDIntegrator(KT, 0.1, math.radians(130), DT)
    integrator.setSolventDensity(10)
    integrator.setShearRate(rate)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(args.seed)
    platform = openmm.Platform.getPlatformByName(args.platform)
    properties = {"Threads": args.threads} if args.threads and args.platform == "CPU" else {}
    context = openmm.Context(system, integrator, platform, properties)
    context.setPositions(x)
    context.setVelocitiesToTemperature(KT / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
        openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), args.seed)
    box = np.array(args.box, dtype=float)

    def count_inside(p):
        return int(analysis.inside(integrator.getSolventPositions(), p, force.getTrianglesInContext(context), box).sum())

    inside0 = count_inside(x)
    print("R0 = %.2f nm, tau = %.1f ps, gamma* = %.2f (rate %.5f/ps), %d vertices, %d solvent particles "
          "(%d inside), %g flip attempts per bond per ps (eta*_mb %s)" % (
              r0, tau, args.shear, rate, len(x), integrator.getNumSolventParticles(), inside0, args.flip_rate,
              _eta_star(args.flip_rate, eta0, r0)), flush=True)
    output = args.output or "shear_%g.csv" % args.shear
    times, angles, rotations = [], [], []
    steps_per_sample = int(round(0.05 * tau / DT))
    samples = int(round(args.taus / 0.05))
    start = time.time()
    stepping = 0.0  # wall time in integrator.step only (no analysis)
    with open(output, "w") as out:
        out.write("t_over_tau,asphericity,inclination,rotation_rate_per_ps,reduced_volume,area_error,volume_error,"
                  "inside\n")
        for k in range(samples + 1):
            if k:
                before = time.time()
                integrator.step(steps_per_sample)
                stepping += time.time() - before
            state = context.getState(getPositions=True, getVelocities=True)
            p = state.getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
            v = state.getVelocities(asNumpy=True).value_in_unit(openmm.unit.nanometer / openmm.unit.picosecond)
            m = force.getMeasurements(context)
            a, theta, omega = analysis.asphericity(p), analysis.inclination_angle(p), analysis.rotation_rate(p, v)
            if p[:, 2].min() < 0 or p[:, 2].max() > box[2]:
                print("warning: the vesicle reaches the Lees-Edwards boundary (z = 0 or %g nm)" % box[2], flush=True)
            n_in = count_inside(p) if k % 20 == 0 or k == samples else -1
            times.append(k * 0.05)
            angles.append(theta)
            rotations.append(omega)
            out.write("%.3f,%.4f,%.4f,%.5f,%.4f,%.5f,%.5f,%d\n" % (
                k * 0.05, a, theta, omega, analysis.reduced_volume(m.area, m.volume), m.area / area - 1,
                m.volume / volume - 1, n_in))
            out.flush()
            if k % 4 == 0:
                print("t = %.2f tau: asphericity %.3f, theta %+.2f rad, V* %.3f, area %+.2f %%, volume %+.2f %% "
                      "(%.0f s)" % (k * 0.05, a, theta, analysis.reduced_volume(m.area, m.volume),
                                    100 * (m.area / area - 1), 100 * (m.volume / volume - 1), time.time() - start),
                      flush=True)
    elapsed = time.time() - start
    half = len(rotations) // 2
    # The motion after the start-up transient: the second half of the run.
    motion = analysis.classify_motion(np.array(times[half:]) * tau, np.array(angles[half:])) \
        if len(times) - half >= 3 else "too short to say"
    print("motion (second half): %s, theta %.3f +- %.3f rad; membrane rotation %.4f /ps = %.2f gamma/2; "
          "inside %d -> %d; %.1f s of wall time per tau on %s (%.1f s in integrator.step), %d steps subdivided, "
          "%d membrane bounces" % (
              motion, np.mean(angles[half:]), np.std(angles[half:]), np.mean(rotations[half:]),
              np.mean(rotations[half:]) / (rate / 2), inside0, count_inside(p), elapsed / args.taus, args.platform,
              stepping / args.taus, integrator.getNumSubdividedSteps(), integrator.getNumMembraneBounces()))


if __name__ == "__main__":
    main()
