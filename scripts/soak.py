#!/usr/bin/env python3
"""Soak runs of the coupled membrane-solvent step (outside CI): a flipping vesicle at rest, in shear and in a
capillary, and an RBC in a capillary, for many MD steps each.

Every --check steps it records, per run: which solvent particles are inside the membrane (per particle: the
solvent comes back in a stable order, so the set inside must stay the same set), NaN anywhere, the area and volume
errors, and the total momentum (conserved at rest: the cell thermostat rescales the velocities relative to each
cell's mean, so it keeps every cell's momentum, and with no walls and no shear the total is conserved to round-off).
A line per check goes to <directory>/<case>.log; the last state is kept in <directory>/<case>.chk
(Context.createCheckpoint, written to a temporary file and renamed, so a killed run never leaves half a checkpoint),
so a run that is stopped resumes from its last check, and the summary covers the whole log, before and after the
restart. The summary is <directory>/summary.txt.

    PYTHONPATH=build/lib/python3/dist-packages /usr/bin/python3 scripts/soak.py --steps 1000000 --check 20000

(162 vertices, box 16^3 nm (capillary: radius 6 nm, box 16 x 16 x 20 nm; shear: box 16 x 16 x 20 nm and a weak
harmonic trap on the vesicle's centre along z), n = 10, h = 0.1 ps, dt = h/20, flips every collision, kappa = 20 kT
or --kappa.)
"""
import argparse
import math
import os
import time

import numpy as np
import openmm

import openmmvesicle as ov
from openmmvesicle import analysis, builders

KT = 1.0
CASES = ("rest", "shear", "capillary", "rbc_capillary")


def build(case, seed, kappa=20.0):
    v, t = builders.sphere(162)
    capillary = case in ("capillary", "rbc_capillary")
    box = (16.0, 16.0, 20.0) if capillary else (16.0, 16.0, 20.0) if case == "shear" else (16.0, 16.0, 16.0)
    extra = {"shear_modulus": 3.4 * KT} if case == "rbc_capillary" else {}
    if capillary:
        v = builders.align(v, longest=2)
    system, x, force = builders.vesicle_system(v, t, box, kT=KT, kappa=kappa, flips=(3.0, 20),
                                               capillary_radius=6.0 if capillary else None, **extra)
    force.setBondFlipSeed(seed)
    if case == "shear":
        # The vesicle diffuses (a few nm per ns) and would reach the Lees-Edwards boundary, which the integrator
        # refuses (in a 16 nm box it did after 5.4e5 steps): a weak harmonic trap on its centre's z, k = 1
        # kJ/mol/nm^2 (thermal amplitude sqrt(kT/k) = 1 nm, period 2 pi sqrt(M/k) = 80 ps for 162 amu).
        trap = openmm.CustomCentroidBondForce(1, "0.5 * k * (z1 - zc)^2")
        trap.addGlobalParameter("k", 1.0)
        trap.addGlobalParameter("zc", box[2] / 2)
        trap.addGroup(list(range(len(x))))
        trap.addBond([0], [])
        system.addForce(trap)
    integrator = ov.MPCDIntegrator(KT, 0.1, math.radians(130), 0.005)
    integrator.setSolventDensity(10)
    integrator.setRandomNumberSeed(seed)
    # The cell thermostat conserves each cell's momentum (it scales the velocities relative to the cell's mean), so
    # at rest the total momentum is conserved with it too; without it the NVE run heats slowly
    # (docs/validation.md, "Soak runs").
    integrator.setThermostat(True)
    if case == "shear":
        integrator.setShearRate(0.5 / 80.6)
    if capillary:
        integrator.setCapillary(6.0)
        integrator.setBodyAcceleration(0, 0, 0.02)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("CPU"))
    context.setPositions(x)
    context.setVelocitiesToTemperature(KT / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
        openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), seed)
    return system, integrator, context, force, np.array(box), t


def run(case, steps, check, directory, seed, kappa=20.0):
    system, integrator, context, force, box, _ = build(case, seed, kappa)
    log = os.path.join(directory, case + ".log")
    chk = os.path.join(directory, case + ".chk")
    masses = np.array([system.getParticleMass(i)._value for i in range(system.getNumParticles())])
    m0 = force.getMeasurements(context)
    area0, volume0 = m0.area, m0.volume

    def observe():
        s = context.getState(getPositions=True, getVelocities=True)
        x = s.getPositions(asNumpy=True)._value
        v = s.getVelocities(asNumpy=True)._value
        sx, sv = integrator.getSolventPositions(), integrator.getSolventVelocities()
        inside = analysis.inside(sx, x, force.getTrianglesInContext(context), box)
        p = (masses[:, None] * v).sum(axis=0) + integrator.getSolventMass() * sv.sum(axis=0)
        finite = bool(np.isfinite(x).all() and np.isfinite(v).all() and np.isfinite(sx).all() and np.isfinite(sv).all())
        m = force.getMeasurements(context)
        return inside, p, finite, m.area / area0 - 1, m.volume / volume0 - 1

    first_inside, p0, _, _, _ = observe()
    done = 0
    if os.path.exists(chk) and os.path.exists(log):
        with open(chk, "rb") as f:
            context.loadCheckpoint(f.read())
        with open(log) as f:
            lines = [l for l in f if l.startswith("step")]
        done = int(lines[-1].split()[1]) if lines else 0
        first_inside = np.load(os.path.join(directory, case + "_inside0.npy"))
        p0 = np.load(os.path.join(directory, case + "_p0.npy"))
    else:
        np.save(os.path.join(directory, case + "_inside0.npy"), first_inside)
        np.save(os.path.join(directory, case + "_p0.npy"), p0)
        with open(log, "w") as f:
            f.write("# %s: %d steps, check every %d, %d inside at the start\n" % (case, steps, check, first_inside.sum()))
    start = time.time()
    while done < steps:
        integrator.step(check)
        done += check
        inside, p, finite, da, dv = observe()
        changed = int((inside != first_inside).sum())
        dp = float(np.abs(p - p0).max())
        with open(log, "a") as f:
            f.write("step %d changed_sides %d finite %d area_error %+.5f volume_error %+.5f momentum_change %.3g "
                    "wall_s %.0f\n" % (done, changed, finite, da, dv, dp, time.time() - start))
        ov.io.write_atomic(chk, context.createCheckpoint())
    return worst_of_log(log, steps)


def worst_of_log(log, steps):
    """The worst values over every check line of a case's log (all segments of a resumed run) up to steps."""
    worst = {"changed": 0, "area": 0.0, "volume": 0.0, "momentum": 0.0, "finite": True, "checks": 0}
    with open(log) as f:
        for line in f:
            if not line.startswith("step"):
                continue
            w = line.split()
            fields = dict(zip(w[0::2], w[1::2]))
            if int(fields["step"]) > steps:
                break
            worst["checks"] += 1
            worst["changed"] = max(worst["changed"], int(fields["changed_sides"]))
            worst["finite"] = worst["finite"] and fields["finite"] == "1"
            worst["area"] = max(worst["area"], abs(float(fields["area_error"])))
            worst["volume"] = max(worst["volume"], abs(float(fields["volume_error"])))
            worst["momentum"] = max(worst["momentum"], float(fields["momentum_change"]))
    return worst


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1000000)
    parser.add_argument("--check", type=int, default=20000)
    parser.add_argument("--cases", nargs="+", default=list(CASES), choices=CASES)
    parser.add_argument("--directory", default="soak")
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--kappa", type=float, default=20.0,
                        help="bending rigidity in kT (default 20, the papers'; a few kT for a floppy membrane, whose "
                             "flips move the surface farther)")
    args = parser.parse_args()
    os.makedirs(args.directory, exist_ok=True)
    with open(os.path.join(args.directory, "summary.txt"), "a") as out:
        for case in args.cases:
            worst = run(case, args.steps, args.check, args.directory, args.seed, args.kappa)
            line = ("%s%s: %d MD steps (%d checks), particles that changed sides (most at any check) %d, all finite %s, "
                    "largest |area error| %.4f, |volume error| %.4f, |momentum change| %.3g amu nm/ps%s"
                    % (case, "" if args.kappa == 20.0 else " (kappa %g kT)" % args.kappa, args.steps, worst["checks"], worst["changed"], worst["finite"], worst["area"], worst["volume"],
                       worst["momentum"], " (conserved: no walls, no shear)" if case == "rest" else " (not conserved: walls/shear/body force)"))
            print(line, flush=True)
            out.write(line + "\n")


if __name__ == "__main__":
    main()
