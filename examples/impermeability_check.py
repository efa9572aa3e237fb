#!/usr/bin/env python3
"""Count the solvent particles inside a fluid vesicle at rest over a long run (physics.md section 4).

A 162-vertex vesicle (bonds about 1 nm, kappa = 20 kBT, tethers, bond flips) in a 10^3 box of solvent at
n = 10, dt = h/20, thermostat on. The count inside (winding number of the membrane) must never change.

    PYTHONPATH=<prefix>/lib/python3/dist-packages /usr/bin/python3 examples/impermeability_check.py --steps 100000
"""
import argparse
import math
import time

import numpy as np
import openmm

import openmmvesicle as ov


def inside(points, vertices, triangles):
    """Whether each point is inside the closed surface: winding number from solid angles > 1/2."""
    result = np.zeros(len(points), dtype=bool)
    for start in range(0, len(points), 2000):
        p = points[start:start + 2000]
        a, b, c = (vertices[triangles[:, k]][None] - p[:, None] for k in range(3))
        la, lb, lc = (np.linalg.norm(q, axis=2) for q in (a, b, c))
        num = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        den = la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + np.einsum("ijk,ijk->ij", a, c) * lb + \
            np.einsum("ijk,ijk->ij", b, c) * la
        result[start:start + 2000] = 2 * np.arctan2(num, den).sum(axis=1) / (4 * math.pi) > 0.5
    return result


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=100000)
    parser.add_argument("--platform", default="CPU")
    args = parser.parse_args()
    v, t = ov.mesh.icosphere(2)
    x = v * 3.3 + 5.0
    system = openmm.System()
    system.setDefaultPeriodicBoxVectors(openmm.Vec3(10, 0, 0), openmm.Vec3(0, 10, 0), openmm.Vec3(0, 0, 10))
    for _ in x:
        system.addParticle(1.0)
    force = ov.builders.membrane_force(t, area=ov.mesh.area(x, t), volume=ov.mesh.volume(x, t), flips=(0.5, 20))
    system.addForce(force)
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(11)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName(args.platform))
    context.setPositions(x)
    context.setVelocitiesToTemperature(120.27, 1)

    def count():
        p = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        tri = np.array(force.getTrianglesInContext(context)).reshape(-1, 3)
        return int(inside(integrator.getSolventPositions(), p, tri).sum())

    first = count()
    start = time.time()
    done, changes = 0, 0
    while done < args.steps:
        integrator.step(5000)
        done += 5000
        n = count()
        changes += n != first
        print("%7d steps: %d inside (start %d), %d flips accepted, %d bounces" % (
            done, n, first, force.getBondFlipStatistics(context)[1], integrator.getNumMembraneBounces()), flush=True)
    print("%d steps in %.0f s; the count changed in %d of %d checks" % (done, time.time() - start, changes,
                                                                       done // 5000))


if __name__ == "__main__":
    main()
