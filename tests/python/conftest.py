import numpy as np
import openmm
import pytest

import openmmvesicle as ov

PLATFORMS = ["Reference", "CPU"]


@pytest.fixture(params=PLATFORMS)
def platform(request):
    return openmm.Platform.getPlatformByName(request.param)


def make_vesicle(subdivisions=3, radius=6.64, kappa=20.0, tether=True):
    """An icosphere membrane at bond length ~1 nm (radius 6.64 nm for 642 vertices) in a System."""
    vertices, triangles = ov.mesh.icosphere(subdivisions)
    positions = vertices * radius
    system = openmm.System()
    for _ in positions:
        system.addParticle(1.0)
    force = ov.MembraneForce()
    for t in triangles:
        force.addTriangle(*t)
    force.setBendingRigidity(kappa)
    if tether:
        force.setTetherParameters(1.0)
    system.addForce(force)
    return system, force, positions, triangles


def energy(context):
    return context.getState(getEnergy=True).getPotentialEnergy().value_in_unit(openmm.unit.kilojoule_per_mole)
