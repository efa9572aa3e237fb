"""The MPCD solvent at non-unit mass, cell size and kT, and at another angle and density: a missing factor of m, a or
kT cannot hide behind m = a = kT = 1 (docs/model.md section 3)."""
import math

import numpy as np
import openmm
import pytest

import openmmvesicle as ov
from openmmvesicle import flows


def sheared_fluid(cells, a, m, kT, n, alpha, rate, seed=5, solutes=0, solute_mass=1.0):
    L = cells * a
    system = openmm.System()
    system.setDefaultPeriodicBoxVectors(openmm.Vec3(L, 0, 0), openmm.Vec3(0, L, 0), openmm.Vec3(0, 0, L))
    system.addParticle(0.0)
    for _ in range(solutes):
        system.addParticle(solute_mass)
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.1)
    # Every parameter set after construction, as a user would.
    integrator.setKT(kT)
    integrator.setCellSize(a)
    integrator.setSolventMass(m)
    integrator.setRotationAngle(alpha)
    integrator.setSolventDensity(n)
    integrator.setShearRate(rate)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(seed)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("CPU"))
    context.setPositions(np.random.default_rng(seed).uniform(0, L, (system.getNumParticles(), 3)))
    context.setVelocitiesToTemperature(kT / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
        openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), seed)
    return system, integrator, context


def measured_viscosity(integrator, rate, blocks, collisions_per_block):
    """Mean and standard error of stress / rate over independent blocks (after 200 collisions of start-up)."""
    integrator.step(200)
    values = []
    for _ in range(blocks):
        integrator.resetShearStress()
        integrator.step(collisions_per_block)
        values.append(integrator.getShearStress() / rate)
    values = np.array(values)
    return values.mean(), values.std(ddof=1) / math.sqrt(blocks)


@pytest.mark.parametrize("a, m, kT, n, alpha_degrees", [
    (0.8, 2.5, 2.49, 10, 130.0),   # non-unit cell size, mass and kT
    (1.0, 1.0, 1.0, 7, 100.0),     # another density and angle
])
def test_viscosity_matches_theory(a, m, kT, n, alpha_degrees):
    # eta = eta_kin + eta_coll (Kikuchi et al.), with the mass, cell size and kT where the formula puts them; at
    # mean free paths lambda = h sqrt(kT/m) of 0.1-0.13 a it holds to about 1 % (docs/model.md section 8). The
    # tolerance: 4 standard errors of the block mean (measured 0.5 % and 1.1 % of eta, 10 blocks of 2000 collisions)
    # plus 2 % for the formula (measured +0.65 % and +1.85 %). A collision that dropped m from
    # the collisional part (eta_coll is proportional to m) would be 60 % off here; one that dropped a or kT, 25 %
    # or more.
    alpha = math.radians(alpha_degrees)
    eta = flows.srd_viscosity(n, kT, m, 0.1, alpha, cell_size=a)[2]
    rate = 0.05
    _, integrator, _ = sheared_fluid(10, a, m, kT, n, alpha, rate)
    mean, error = measured_viscosity(integrator, rate, blocks=10, collisions_per_block=2000)
    assert abs(mean - eta) < 4 * error + 0.02 * eta, (mean, error, eta)
    assert error < 0.015 * eta  # 4 sigma + 2 % stays below 10 %: the test tells a 10 % error


def test_thermostat_and_collisions_give_kt_at_non_unit_mass():
    # At rest with the cell thermostat: the solvent at (m/2) <v^2> = 3/2 kT with m = 2.5, kT = 2.49, and 40
    # solutes of mass 7 equilibrated by the collisions alone to the same temperature. Errors: solvent 10^4
    # particles, 50 samples 5 collisions apart: relative sqrt(2/3 / 5e5) = 0.12 %, tolerance 1 % (8 sigma);
    # solutes: 40 x 200 samples (correlated over ~5 collisions, about 40 x 40 independent): relative
    # sqrt(2/3 / 1600) = 2 %, tolerance 8 % (4 sigma). A thermostat or collision that used m = 1 would be 150 %
    # off.
    m, kT, M = 2.5, 2.49, 7.0
    system, integrator, context = sheared_fluid(10, 1.0, m, kT, 10, math.radians(130), 0.0, solutes=40,
                                                solute_mass=M)
    integrator.step(300)
    solvent, solutes = [], []
    for _ in range(200):
        integrator.step(5)
        if len(solvent) < 50:
            solvent.append(integrator.getSolventKineticEnergy() / (1.5 * integrator.getNumSolventParticles()))
        v = context.getState(getVelocities=True).getVelocities(asNumpy=True)._value[1:]
        solutes.append(0.5 * M * (v ** 2).sum() / (1.5 * len(v)))
    assert np.mean(solvent) == pytest.approx(kT, rel=0.01)
    assert np.mean(solutes) == pytest.approx(kT, rel=0.08)


def test_collisions_conserve_momentum_with_solutes_at_non_unit_masses():
    # Without thermostat, walls or shear every collision conserves the total momentum m sum v + M sum V exactly
    # (the cell mean is mass-weighted): with m = 2.5 and solutes of mass 7 it may change by round-off only
    # (sums of 1e4 terms of order sqrt(m kT) ~ 2.5: ~1e-11); a collision that weighted the solvent with m = 1 in
    # the cell mean would move ~1 amu nm/ps per collision.
    m, kT, M = 2.5, 2.49, 7.0
    system, integrator, context = sheared_fluid(10, 1.0, m, kT, 10, math.radians(130), 0.0, solutes=40,
                                                solute_mass=M)
    integrator.setThermostat(False)

    def momentum():
        v = context.getState(getVelocities=True).getVelocities(asNumpy=True)._value[1:]
        return m * integrator.getSolventVelocities().sum(axis=0) + M * v.sum(axis=0)

    before = momentum()
    integrator.step(100)
    np.testing.assert_allclose(momentum(), before, rtol=0, atol=1e-8)


@pytest.mark.parametrize("walls", ["capillary", "slit"])
def test_mirror_image_walls_without_thermostat_conserve_energy(walls):
    # The default wall scheme (MirrorImages) and no thermostat: bounce-back and the collisions, image cells
    # included, keep the solvent's kinetic energy to round-off (a fluid at rest, no body force). The images are
    # copies of real velocities (with the capillary's heavier mass factor): without the energy rescaling of the
    # cut cells they heat a capillary without bound (2 -> 665 kT over 2000 collisions) and cool a slit by 6 % over
    # 4000. Non-unit m, a, kT.
    m, a, kT = 2.5, 0.8, 2.49
    system = openmm.System()
    lz = 6 * a if walls == "capillary" else 10 * a   # the capillary is along z, the slit's plates across it
    system.setDefaultPeriodicBoxVectors(openmm.Vec3(11 * a, 0, 0), openmm.Vec3(0, 11 * a, 0), openmm.Vec3(0, 0, lz))
    system.addParticle(0.0)
    integrator = ov.MPCDIntegrator(kT, 0.1, math.radians(130), 0.1)
    integrator.setCellSize(a)
    integrator.setSolventMass(m)
    integrator.setRandomNumberSeed(21)
    if walls == "capillary":
        integrator.setCapillary(4.0 * a)
    else:
        integrator.setSlit(4.0 * a)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("CPU"))
    context.setPositions([openmm.Vec3(0, 0, 0)])
    e0 = integrator.getSolventKineticEnergy()
    assert e0 == pytest.approx(1.5 * integrator.getNumSolventParticles() * kT, rel=0.05)
    integrator.step(300)
    assert integrator.getSolventKineticEnergy() == pytest.approx(e0, rel=1e-9)
