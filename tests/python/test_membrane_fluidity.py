"""Bond flips make the membrane fluid: vertices diffuse apart with flips and stay tethered without them."""
import math

import numpy as np
import openmm
import pytest

import openmmvesicle as ov
from openmmvesicle import builders, mesh


def initial_neighbour_separation(flips, steps, seed=3):
    """Mean squared distance (nm^2) between the vertices that were bonded at the start, every 1000 steps, and
    the largest such distance (nm), for a 162-vertex vesicle under Langevin friction (no solvent)."""
    x, t = builders.sphere(162)
    x = x - x.mean(axis=0) + 10
    system = openmm.System()
    system.setDefaultPeriodicBoxVectors(openmm.Vec3(20, 0, 0), openmm.Vec3(0, 20, 0), openmm.Vec3(0, 0, 20))
    for _ in x:
        system.addParticle(1.0)
    force = builders.membrane_force(t, area=mesh.area(x, t), volume=mesh.volume(x, t), flips=flips)
    force.setBondFlipSeed(seed)
    system.addForce(force)
    integrator = ov.MPCDIntegrator(1.0, 0.05, math.pi / 2, 0.005)
    integrator.setSolventDensity(0)
    integrator.setFriction(1.0)
    integrator.setRandomNumberSeed(seed)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("CPU"))
    context.setPositions(x)
    context.setVelocitiesToTemperature(120.27, seed)
    pairs = mesh.edges(t)
    mean, largest = [], 0.0
    for _ in range(steps // 1000):
        integrator.step(1000)
        p = context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        d2 = ((p[pairs[:, 0]] - p[pairs[:, 1]]) ** 2).sum(axis=1)
        mean.append(d2.mean())
        largest = max(largest, math.sqrt(d2.max()))
    return np.array(mean), largest, force.getBondFlipStatistics(context)


def test_without_flips_vertices_keep_their_neighbours():
    mean, largest, (attempted, accepted) = initial_neighbour_separation(None, 4000)
    assert attempted == 0 and accepted == 0
    # The bonds never break: no two initial neighbours get farther apart than the tether's l_max = 1.33 nm.
    assert largest < 1.33
    assert np.ptp(mean) < 0.05  # measured 0.01 nm^2: thermal fluctuation of bonds of ~1 nm


def test_with_flips_vertices_diffuse_and_faster_flips_diffuse_faster():
    fast, fast_largest, (_, fast_accepted) = initial_neighbour_separation((0.5, 10), 10000)  # 10 per bond per ps
    slow, _, (_, slow_accepted) = initial_neighbour_separation((0.1, 10), 10000)             # 2 per bond per ps
    assert fast_accepted > 0 and slow_accepted > 0
    # Over 50 ps former neighbours move apart far beyond any bond (l_max^2 = 1.77 nm^2): measured 1.07 -> 5.2 nm^2
    # at 10 flips per bond per ps and 1.07 -> 2.9 nm^2 at 2; on a sphere of radius 3.6 nm the mean square
    # distance of two random points is 2 R^2 = 26 nm^2, far from saturation.
    assert fast_largest > 1.33 * 2
    assert fast[-1] - fast[0] > 2.0
    assert slow[-1] - slow[0] > 0.5
    assert fast[-1] - fast[0] > slow[-1] - slow[0]
    # Diffusive: the separation keeps growing over the run (second half grows too).
    assert fast[-1] > fast[len(fast) // 2] + 0.5
