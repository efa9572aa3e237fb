"""A vesicle carried by Poiseuille flow in a capillary: the walls hold its vertices, the membrane holds the solvent."""
import math

import numpy as np
import openmm
import pytest

import openmmvesicle as ov
from crosschecks import assert_each_particle_stays_on_its_side
from openmmvesicle import builders, flows, mesh


@pytest.mark.parametrize("shear_modulus", [0.0, 3.4], ids=["fluid", "rbc"])
def test_vesicle_in_capillary_flow_is_carried_downstream_and_stays_impermeable(shear_modulus):
    # A 162-vertex vesicle (radius 3.3 nm) in a capillary of radius 5 nm, g = 0.05 nm/ps^2 along z, 10^4 MD steps
    # (50 ps). The body force acts on the solvent near the membrane as a kick per MD step (straight paths for
    # the contact test) and a particle bouncing from the wall is tested against the membrane again: before
    # both, one particle crossed within 2000 steps (measured). The same for a red blood cell (the fixed spring
    # network of docs/model.md section 2 on the vertices, mu = 3.4 kT/nm^2, an OpenMM HarmonicBondForce in the
    # System beside the MembraneForce): the network must ride along, keep the solvent out and hold its springs
    # (no spring stretched beyond l_max: they start as the mesh's bonds).
    v, t = mesh.icosphere(2)
    box = np.array([14.0, 14.0, 16.0])
    extra = {"shear_modulus": shear_modulus} if shear_modulus else {}
    system, x, force = builders.vesicle_system(v * 3.3, t, box, capillary_radius=5.0, flips=(0.5, 20), **extra)
    force.setBondFlipSeed(3)  # a fixed seed: the same run on every machine (0 would draw one per Context)
    springs = [f for f in system.getForces() if isinstance(f, openmm.HarmonicBondForce)]
    assert len(springs) == (1 if shear_modulus else 0)
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
    integrator.setCapillary(5.0)
    integrator.setBodyAcceleration(0, 0, 0.05)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(2)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName("CPU"))
    context.setPositions(x)
    context.setVelocitiesToTemperature(120.27, 2)

    def positions():
        return context.getState(getPositions=True).getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)

    def held_by_the_wall(block):
        p = positions()
        assert np.hypot(p[:, 0] - 7, p[:, 1] - 7).max() < 5.0, "a vertex left the capillary"

    p0 = positions()
    assert_each_particle_stays_on_its_side(context, integrator, force, blocks=10, steps=1000, box=box,
                                           after_block=held_by_the_wall)
    p = positions()
    # Carried by the flow: the centre line moves at v_max = n m g R^2 / (4 eta) (0.36 nm/ps), the mean at half
    # that; the vesicle moved 10.6 nm in 50 ps (measured), between the two.
    eta = flows.srd_viscosity(10, 1.0, 1.0, 0.1, math.radians(130))[2]
    v_max = 10 * 0.05 * 25 / (4 * eta)
    moved = p[:, 2].mean() - p0[:, 2].mean()
    assert 0.3 * v_max * 50 < moved < v_max * 50 + 2.0
    for network in springs:
        # Each spring fluctuates about its rest length by sqrt(kT / k_el) = 0.36 nm (k_el = 4 mu / sqrt(3)); none
        # may be off by more than 6 sigma (a network torn by the flow or by flips would be).
        ends = np.array([network.getBondParameters(b)[:2] for b in range(network.getNumBonds())])
        rest = np.array([network.getBondParameters(b)[2].value_in_unit(openmm.unit.nanometer)
                         for b in range(network.getNumBonds())])
        sigma = math.sqrt(1.0 / (4 * shear_modulus / math.sqrt(3)))
        stretch = np.linalg.norm(p[ends[:, 0]] - p[ends[:, 1]], axis=1) - rest
        assert np.abs(stretch).max() < 6 * sigma
