"""A second solvent species inside the membranes (MPCDIntegrator.setSolventMassInside): which particles get it,
that they keep it, both species at kT, the same on every platform, checkpoints, XML and bad input; and the
viscosity ratio it gives (openmmvesicle.flows.viscosity_ratio)."""
import math

import numpy as np
import openmm
import pytest

import openmmvesicle as ov
import contexts
from crosschecks import assert_checkpoint_continues_exactly, assert_same_on_platforms, state_of
from openmmvesicle import analysis, builders, flows

KT, M_OUT, M_IN = 2.49, 1.5, 4.0   # kJ/mol, amu (non-unit: a missing factor of m or kT shows)
BOX = (16.0, 16.0, 16.0)


def vesicle(platform="CPU", properties=None, seed=3, mass_inside=M_IN):
    """A 162-vertex fluid vesicle (flips) in the solvent, the inside solvent of mass_inside."""
    v, t = builders.sphere(162)
    system, x, force = builders.vesicle_system(v, t, BOX, mass=2.0, kT=KT, flips=(3.0, 20))
    force.setBondFlipSeed(seed)
    integrator = ov.MPCDIntegrator(KT, 0.1, math.radians(130), 0.005)
    integrator.setSolventMass(M_OUT)
    integrator.setSolventMassInside(mass_inside)
    integrator.setThermostat(True)
    integrator.setRandomNumberSeed(seed)
    context = contexts.start(system, integrator, x, KT, seed, platform, properties)
    return system, integrator, context, force


def inside(context, integrator, force):
    x = context.getState(getPositions=True).getPositions(asNumpy=True)._value
    return analysis.inside(integrator.getSolventPositions(), x, force.getTrianglesInContext(context), BOX)


def test_the_solvent_inside_takes_its_mass_keeps_it_and_both_species_are_at_kt():
    # At the first step every particle inside the membrane (winding number, in Python) and no other gets the
    # inside mass; after 4000 steps (200 collisions, flips on) the same particles still have it, particle by
    # particle. Each species' kinetic temperature, averaged over 40 samples 10 collisions apart (the thermostat
    # redraws every cell's energy at each collision): sigma = sqrt(2 / (3 N)) / sqrt(40) = 0.34 % for the 1,450
    # inside, 0.07 % for the 39,000 outside; asserted within 1.5 % (4.4 sigma inside).
    system, integrator, context, force = vesicle()
    assert set(integrator.getSolventMasses()) == {M_OUT}  # not yet assigned
    integrator.step(1)
    masses = np.array(integrator.getSolventMasses())
    first = inside(context, integrator, force)
    assert 1300 < first.sum() < 1600
    assert np.array_equal(masses == M_IN, first) and np.all(masses[~first] == M_OUT)
    temperatures = []
    for _ in range(40):
        integrator.step(100)
        v = integrator.getSolventVelocities()
        k = masses[:, None] * v ** 2
        temperatures.append((k[first].sum() / (3 * first.sum() * KT), k[~first].sum() / (3 * (~first).sum() * KT)))
    t_in, t_out = np.mean(temperatures, axis=0)
    print("T_in / kT", t_in, "T_out / kT", t_out)
    assert abs(t_in - 1) < 0.015 and abs(t_out - 1) < 0.015
    now = inside(context, integrator, force)
    assert np.array_equal(now, first)
    assert np.array_equal(np.array(integrator.getSolventMasses()) == M_IN, now)


def test_two_species_are_the_same_on_reference_and_cpu_and_continue_from_a_checkpoint():
    # 60 MD steps (3 collisions, the species assigned at the first): bit for bit on Reference, CPU 1 and 2 threads;
    # and a checkpoint taken after them continues exactly, masses included.
    def run(name, properties):
        system, integrator, context, force = vesicle(name, properties)
        integrator.step(60)
        return dict(state_of(context, integrator, force), masses=np.array(integrator.getSolventMasses()))
    assert_same_on_platforms(run)

    system, integrator, context, force = vesicle()
    integrator.step(30)
    assert_checkpoint_continues_exactly(
        context, integrator.step, lambda: dict(state_of(context, integrator, force),
                                               masses=np.array(integrator.getSolventMasses())), 50)


def test_the_inside_mass_goes_through_xml_and_bad_values_raise():
    i = ov.MPCDIntegrator(KT, 0.1, math.radians(130), 0.005)
    i.setSolventMassInside(M_IN)
    copy = ov.MPCDIntegrator.cast(openmm.XmlSerializer.deserialize(openmm.XmlSerializer.serialize(i)))
    assert copy.getSolventMassInside() == M_IN
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(openmm.OpenMMException, match="mass inside the membranes"):
            i.setSolventMassInside(bad)


def test_the_viscosity_ratio_follows_the_srd_formula_and_inverts():
    # eta = eta_kin + eta_coll, eta_kin does not depend on m and eta_coll grows in proportion to it: the ratio of
    # the inside fluid's viscosity to the outside's, and the inside mass that gives a ratio, at non-unit values.
    n, h, alpha, a = 10, 0.1, math.radians(130), 0.8
    kin, coll, eta = flows.srd_viscosity(n, KT, M_OUT, h, alpha, a)
    ratio = flows.viscosity_ratio(M_IN, M_OUT, n, KT, h, alpha, a)
    assert ratio == pytest.approx((kin + coll * M_IN / M_OUT) / eta, rel=1e-12)
    m = flows.mass_for_viscosity_ratio(5.0, M_OUT, n, KT, h, alpha, a)
    assert flows.viscosity_ratio(m, M_OUT, n, KT, h, alpha, a) == pytest.approx(5.0, rel=1e-12)
    with pytest.raises(ValueError, match="ratio"):
        flows.mass_for_viscosity_ratio(0.01, M_OUT, n, KT, h, alpha, a)  # would need a negative mass


def test_runs_take_a_viscosity_ratio_and_an_rbc_in_shear(tmp_path):
    # runs.shear(..., viscosity_ratio=5, rbc=True): the inside solvent's mass from flows.mass_for_viscosity_ratio,
    # the RBC's spring network as a second force; viscosity_ratio=1 leaves one species; a ratio that needs a
    # negative mass raises.
    import os
    from openmmvesicle import runs
    disc = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "paper", "data", "vesicle_discocyte.npz")
    run = runs.shear(1.0, taus=0.01, vesicle=disc, viscosity_ratio=5.0, rbc=True, output=str(tmp_path / "s"))
    expected = flows.mass_for_viscosity_ratio(5.0, 1.0, runs.DENSITY, runs.KT, runs.H, runs.ALPHA)
    assert run.integrator.getSolventMassInside() == pytest.approx(expected, rel=1e-12)
    assert run.parameters["viscosity_ratio"] == 5.0 and run.system.getNumForces() == 2
    plain = runs.capillary(1.0, taus=0.01, vesicle=disc, output=str(tmp_path / "c"))
    assert plain.integrator.getSolventMassInside() == 0.0
    with pytest.raises(ValueError, match="ratio"):
        runs.capillary(1.0, taus=0.01, vesicle=disc, viscosity_ratio=0.01, output=str(tmp_path / "d"))


@pytest.mark.parametrize("rule,angular", [("MPC-AT", False), ("SRD", True), ("MPC-AT", True)])
def test_the_viscosity_ratio_of_each_collision_rule_inverts(rule, angular):
    # flows.collision_viscosity picks the rule's formula (the angle is SRD's only); the ratio and its inverse use
    # it, at non-unit values; an unknown rule is refused by name.
    n, h, alpha, a = 10, 0.1, math.radians(130), 0.8
    if rule == "SRD":
        expected = flows.srd_viscosity(n, KT, M_OUT, h, alpha, a, angular_momentum=angular)
    else:
        expected = flows.mpc_at_viscosity(n, KT, M_OUT, h, a, angular_momentum=angular)
    assert flows.collision_viscosity(n, KT, M_OUT, h, alpha, rule, angular, a) == expected
    kin, coll, eta = expected
    ratio = flows.viscosity_ratio(M_IN, M_OUT, n, KT, h, alpha, a, angular_momentum=angular, rule=rule)
    assert ratio == pytest.approx((kin + coll * M_IN / M_OUT) / eta, rel=1e-12)
    m = flows.mass_for_viscosity_ratio(5.0, M_OUT, n, KT, h, alpha, a, angular_momentum=angular, rule=rule)
    assert flows.viscosity_ratio(m, M_OUT, n, KT, h, alpha, a, angular_momentum=angular,
                                 rule=rule) == pytest.approx(5.0, rel=1e-12)
    with pytest.raises(ValueError, match="MPC-AT"):
        flows.collision_viscosity(n, KT, M_OUT, h, alpha, "DPD")


def test_runs_take_a_collision_rule_with_its_viscosity_and_mass(tmp_path):
    # runs.shear(collision="MPC-AT+a", viscosity_ratio=3): the integrator follows the rule, tau comes from that
    # rule's eta0 and the inside mass from its formula; eta_mb_star (calibrated in SRD) is refused with another
    # rule, and an unknown rule by name.
    import os
    from openmmvesicle import MPCDIntegrator, runs
    disc = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "paper", "data", "vesicle_discocyte.npz")
    srd = runs.shear(1.0, taus=0.01, vesicle=disc, output=str(tmp_path / "s"))
    run = runs.shear(1.0, taus=0.01, vesicle=disc, viscosity_ratio=3.0, collision="MPC-AT+a",
                     output=str(tmp_path / "a"))
    i = run.integrator
    assert i.getCollisionRule() == MPCDIntegrator.AndersenThermostat and i.getAngularMomentumConservation()
    eta0 = flows.mpc_at_viscosity(runs.DENSITY, runs.KT, 1.0, runs.H, angular_momentum=True)[2]
    assert run.parameters["eta0"] == pytest.approx(eta0, rel=1e-12)
    assert run.tau / srd.tau == pytest.approx(eta0 / srd.parameters["eta0"], rel=1e-12)
    assert i.getSolventMassInside() == pytest.approx(flows.mass_for_viscosity_ratio(
        3.0, 1.0, runs.DENSITY, runs.KT, runs.H, runs.ALPHA, angular_momentum=True, rule="MPC-AT"), rel=1e-12)
    assert not srd.integrator.getAngularMomentumConservation()
    cap = runs.capillary(1.0, taus=0.01, vesicle=disc, collision="SRD+a", output=str(tmp_path / "c"))
    assert cap.integrator.getCollisionRule() == MPCDIntegrator.StochasticRotation
    assert cap.integrator.getAngularMomentumConservation()
    with pytest.raises(ValueError, match="calibrated"):
        runs.shear(1.0, taus=0.01, vesicle=disc, eta_mb_star=1.0, collision="SRD+a", output=str(tmp_path / "e"))
    with pytest.raises(ValueError, match="MPC-AT"):
        runs.capillary(1.0, taus=0.01, vesicle=disc, collision="DPD", output=str(tmp_path / "d"))


def couette(angular, platform="CPU", properties=None, ratio=5.0, a=0.8, m_out=2.5, kT=1.6, rate=0.05, seed=7):
    """A two-fluid plane Couette flow: Lees-Edwards shear (flow x, gradient z) in an 8 x 8 x 24-cell box, the
    solvent between the planes z = 6a and 18a (setSolventSlab) of the mass that makes it ``ratio`` times as viscous
    (SRD or SRD+a formula), the cell thermostat on. kT = 1.6 with m = 2.5 keeps the mean free path at 0.1 a."""
    alpha = math.radians(130)
    m_in = flows.mass_for_viscosity_ratio(ratio, m_out, 10, kT, 0.1, alpha, a, angular_momentum=angular)
    system = openmm.System()
    system.setDefaultPeriodicBoxVectors(openmm.Vec3(8 * a, 0, 0), openmm.Vec3(0, 8 * a, 0), openmm.Vec3(0, 0, 24 * a))
    system.addParticle(0.0)
    integrator = ov.MPCDIntegrator(kT, 0.1, alpha, 0.1)
    integrator.setCellSize(a)
    integrator.setSolventMass(m_out)
    integrator.setSolventMassInside(m_in)
    integrator.setSolventSlab(6 * a, 18 * a)
    integrator.setAngularMomentumConservation(angular)
    integrator.setThermostat(True)
    integrator.setShearRate(rate)
    integrator.setRandomNumberSeed(seed)
    context = openmm.Context(system, integrator, openmm.Platform.getPlatformByName(platform), properties or {})
    context.setPositions([openmm.Vec3(0, 0, 0)])
    return integrator, context, m_in


@pytest.mark.parametrize("angular", [False, True])
def test_a_two_fluid_couette_flow_shears_each_layer_in_inverse_proportion_to_its_viscosity(angular):
    # Steady plane Couette flow through two layers carries one shear stress, so the shear rates stand in the
    # inverse ratio of the viscosities: gamma_in / gamma_out = 1 / lambda at lambda = 5, with plain SRD and with
    # SRD+a (each with its own formula for the mass). The slopes of the mean v_x in 24 slabs, away from the planes
    # (inside over 10 a, outside over 10 a across the Lees-Edwards boundary, where v_x jumps by the shear rate
    # times L_z); 600 profiles after 3000 collisions to settle, the error from 10 blocks; 1/lambda within
    # 4 sigma + 2 % (the formulas' accuracy). Every particle keeps its side of the planes.
    a, rate = 0.8, 0.05
    integrator, context, m_in = couette(angular)
    integrator.step(3000)
    L = 24 * a
    centres = (np.arange(24) + 0.5) * a
    profiles = []
    for _ in range(600):
        integrator.step(10)
        x, v = integrator.getSolventPositions(), integrator.getSolventVelocities()
        k = np.minimum((x[:, 2] / a).astype(int), 23)
        profiles.append(np.bincount(k, weights=v[:, 0], minlength=24) / np.bincount(k, minlength=24))
    masses = np.array(integrator.getSolventMasses())
    z = integrator.getSolventPositions()[:, 2]
    heavy = masses > 0.5 * (m_in + 2.5)
    assert np.all((z[heavy] > 6 * a) & (z[heavy] < 18 * a)) and not np.any((z[~heavy] > 6 * a) & (z[~heavy] < 18 * a))

    def slopes(p):
        inner = (centres > 7 * a) & (centres < 17 * a)
        zo = np.concatenate([centres[centres > 19 * a], centres[centres < 5 * a] + L])
        vo = np.concatenate([p[centres > 19 * a], p[centres < 5 * a] + rate * L])
        return np.polyfit(centres[inner], p[inner], 1)[0], np.polyfit(zo, vo, 1)[0]
    ratios = np.array([s[0] / s[1] for s in (slopes(b.mean(axis=0)) for b in np.array_split(np.array(profiles), 10))])
    mean, error = ratios.mean(), ratios.std(ddof=1) / math.sqrt(len(ratios))
    print("angular", angular, "gamma_in / gamma_out", mean, "+-", error)
    assert 4 * error < 0.15 * 0.2  # resolved to 15 % of 1/lambda
    assert abs(mean - 0.2) < 4 * error + 0.02 * 0.2


def test_the_slab_is_the_same_on_reference_and_cpu_goes_through_xml_and_bad_input_raises():
    def run(name, properties):
        integrator, context, _ = couette(False, name, properties)
        integrator.step(5)
        return {"x": integrator.getSolventPositions(), "v": integrator.getSolventVelocities(),
                "masses": np.array(integrator.getSolventMasses())}
    assert_same_on_platforms(run)
    i = ov.MPCDIntegrator(KT, 0.1, math.radians(130), 0.1)
    i.setSolventSlab(3.0, 9.0)
    copy = ov.MPCDIntegrator.cast(openmm.XmlSerializer.deserialize(openmm.XmlSerializer.serialize(i)))
    assert copy.getSolventSlab() == [3.0, 9.0] and copy.hasSolventSlab()
    for bad in ((5.0, 2.0), (-1.0, 3.0), (float("nan"), 3.0)):
        with pytest.raises(openmm.OpenMMException, match="slab"):
            i.setSolventSlab(*bad)
    # planes too near the box's z faces, or with walls, or with a membrane: a clear error at the Context
    system = openmm.System()
    system.setDefaultPeriodicBoxVectors(openmm.Vec3(6, 0, 0), openmm.Vec3(0, 6, 0), openmm.Vec3(0, 0, 12))
    system.addParticle(0.0)
    for configure, message in ((lambda j: j.setSolventSlab(0.5, 6.0), "z faces"),
                               (lambda j: (j.setSolventSlab(3.0, 9.0), j.setCapillary(2.0)), "periodic geometry")):
        j = ov.MPCDIntegrator(KT, 0.1, math.radians(130), 0.1)
        configure(j)
        with pytest.raises(openmm.OpenMMException, match=message):
            openmm.Context(system, j, openmm.Platform.getPlatformByName("Reference")).getIntegrator().step(1)
    j = ov.MPCDIntegrator(KT, 0.1, math.radians(130), 0.005)
    j.setSolventSlab(3.0, 13.0)
    sys2, x, _ = builders.vesicle_system(*builders.sphere(42), BOX, kT=KT)
    context = openmm.Context(sys2, j, openmm.Platform.getPlatformByName("Reference"))
    context.setPositions(x)
    with pytest.raises(openmm.OpenMMException, match="membranes"):
        j.step(1)
