"""Bad input raises a clear OpenMMException naming what is wrong, never a crash or a hang.
The random corruptions are in test_fuzz.py; these are the cases by name."""
import math
import os
import sys
import time

import numpy as np
import openmm
import pytest

import openmmvesicle as ov
from openmmvesicle import builders

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))
import fuzz  # noqa: E402

BOX = (8.0, 8.0, 8.0)


def small(density=3, integrator=None, platform="CPU"):
    """A 42-vertex flipping vesicle in an 8 nm box of solvent: context, integrator, positions, force."""
    v, t = builders.sphere(42)
    system, x, force = builders.vesicle_system(v, t, BOX, flips=(3.0, 5))
    if integrator is None:
        integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
        integrator.setSolventDensity(density)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName(platform))
    context.setPositions(x)
    return context, integrator, x, force


@pytest.mark.parametrize("what, value, message", [
    ("position", float("nan"), "particle 3 has a position that is not finite"),
    ("position", 1e30, "particle 3 is at .* more than 10\\^5 box lengths"),
    ("velocity", float("inf"), "particle 3 has a velocity that is not finite"),
    ("velocity", 1e9, "particle 3 has a velocity .* above .* nm/ps"),
])
def test_a_bad_position_or_velocity_raises_naming_the_particle(what, value, message):
    context, integrator, x, _ = small()
    if what == "position":
        x = x.copy()
        x[3, 1] = value
        context.setPositions(x)
    else:
        v = np.zeros_like(x)
        v[3, 2] = value
        context.setVelocities(v)
    with pytest.raises(openmm.OpenMMException, match=message):
        integrator.step(1)


def test_a_non_finite_vertex_raises_under_a_standard_integrator_too():
    context, integrator, x, force = small(integrator=openmm.VerletIntegrator(1e-4))
    x = x.copy()
    x[7, 0] = float("nan")
    context.setPositions(x)
    with pytest.raises(openmm.OpenMMException, match="particle 7 is not finite"):
        integrator.step(1)
    with pytest.raises(openmm.OpenMMException, match="particle 7 is not finite"):
        force.getMeasurements(context)


def test_a_step_that_cannot_make_progress_raises_naming_the_particle():
    # An energy tolerance no sub-step can meet: every half is halved again. Without a budget that would be 2^21
    # sub-steps per step (minutes); the step gives up after 4096 and names the fastest vertex.
    context, integrator, x, _ = small()
    integrator.setStepEnergyTolerance(1e-300)
    context.setPositions((x - x.mean(axis=0)) * 0.8 + 4.0)  # bonds of 0.8 nm: in the repulsion's steep range
    v = np.zeros_like(x)
    v[7] = (3.0, 0, 0)
    context.setVelocities(v)
    start = time.time()
    with pytest.raises(openmm.OpenMMException, match="cannot make progress.*fastest vertex is particle 7"):
        integrator.step(5)
    assert time.time() - start < 10


@pytest.mark.parametrize("change, message", [
    (lambda i: i.setKT(1e300), "thermal path per collision"),
    (lambda i: i.setShearRate(100.0), "shear rate 100 /ps times the collision time"),
    (lambda i: i.setBodyAcceleration(0, 0, 1e12), "body acceleration"),
    (lambda i: i.setSolventDensity(1e5), "more than 10\\^4"),
    (lambda i: (i.setKT(0.005), i.setCellSize(1e-4)), "more than 65536 cells along x"),
])
def test_absurd_but_finite_integrator_values_raise_when_the_context_is_made(change, message):
    # Values read from a damaged file that are finite but would overflow the solvent within a few collisions (or
    # allocate without bound) are refused.
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
    integrator.setSolventDensity(3)
    change(integrator)
    with pytest.raises(openmm.OpenMMException, match=message):
        small(integrator=integrator)


def test_an_unknown_geometry_in_the_xml_raises():
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
    xml = openmm.XmlSerializer.serialize(integrator).replace('geometry="0"', 'geometry="7"')
    with pytest.raises(openmm.OpenMMException, match="unknown geometry 7"):
        openmm.XmlSerializer.deserialize(xml)


def test_a_huge_membrane_index_raises_instead_of_allocating():
    force = ov.MembraneForce()
    with pytest.raises(openmm.OpenMMException, match="membrane index 2000000000 is above"):
        force.setAreaConstraint(1.0, 1.0, 2000000000)
    with pytest.raises(openmm.OpenMMException, match="membrane index 2147483647 is above"):
        force.addTriangle(0, 1, 2, 2147483647)


def test_a_checkpoint_that_fails_half_way_leaves_a_context_that_refuses_to_step():
    # A checkpoint whose frame is intact but whose last part is wrong fails after the solvent was already read:
    # the Context then refuses to step (instead of running on half a state) until a good checkpoint is loaded.
    context, integrator, _, _ = small()
    integrator.step(30)
    good = bytes(context.createCheckpoint())
    at = good.find(fuzz.MPCD_MAGIC)
    magic, fmt, length, _ = fuzz.FRAME.unpack_from(good, at)
    begin = at + fuzz.FRAME.size
    payload = bytearray(good[begin:begin + length])
    payload[-40:] = b"x" * 40  # the random state of the friction, at the end of the payload
    bad = good[:at] + fuzz.FRAME.pack(magic, fmt, len(payload), fuzz.fnv1a(bytes(payload))) + bytes(payload) + \
        good[begin + length:]
    with pytest.raises(openmm.OpenMMException, match="truncated"):
        context.loadCheckpoint(bad)
    with pytest.raises(openmm.OpenMMException, match="last loadCheckpoint\\(\\) failed"):
        integrator.step(1)
    context.loadCheckpoint(good)
    integrator.step(5)


def test_deserialize_refuses_a_cut_document_before_openmms_parser_reads_past_its_end():
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
    good = openmm.XmlSerializer.serialize(integrator)
    assert isinstance(ov.io.deserialize(good), openmm.Integrator)
    with pytest.raises(ValueError, match="damaged or cut short"):
        ov.io.deserialize(good[:len(good) // 2])


def test_a_solvent_velocity_beyond_ten_thousand_cells_per_collision_raises():
    context, integrator, _, _ = small()
    v = integrator.getSolventVelocities()
    v[11, 0] = 1e9
    with pytest.raises(openmm.OpenMMException, match="solvent particle 11 has a velocity above"):
        integrator.setSolventVelocities(v)
