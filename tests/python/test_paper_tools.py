"""The analysis tools of the paper's reproduction (examples/paper): shape classification, WHAM, the asphericity
umbrella and the phenomenological shape model, each against a case whose answer is known exactly."""
import math

import numpy as np
import openmm
import pytest

from openmmvesicle import analysis, builders, mesh


def test_classify_shape():
    assert analysis.classify_shape(np.full(50, 0.2)) == "discocyte"
    assert analysis.classify_shape(np.full(50, 0.8)) == "prolate"
    one_turn = np.concatenate([np.full(20, 0.2), np.full(30, 0.8)])
    assert analysis.classify_shape(one_turn) == "prolate"          # one passage: a transition, not oscillating
    wave = 0.5 + 0.3 * np.sin(np.linspace(0, 4 * math.pi, 200))    # 0.2 <-> 0.8, twice
    assert analysis.classify_shape(wave) == "oscillating"
    small = 0.5 + 0.05 * np.sin(np.linspace(0, 20 * math.pi, 200))  # crosses 0.5 often but never leaves the band
    assert analysis.classify_shape(small) in ("discocyte", "prolate")
    with pytest.raises(ValueError, match="finite"):
        analysis.classify_shape([0.2, float("nan")])
    with pytest.raises(ValueError, match="non-empty"):
        analysis.classify_shape([])


def test_wham_recovers_a_double_well():
    # Exact samples of exp(-F - U_i) on a fine grid for F = 3 (q^2 - 1)^2 (kT = 1) and 13 windows k = 20.
    rng = np.random.default_rng(7)
    grid = np.linspace(-2, 2, 4001)
    exact = 3 * (grid ** 2 - 1) ** 2
    centres = np.linspace(-1.6, 1.6, 13)
    samples = []
    for c in centres:
        w = np.exp(-exact - 10 * (grid - c) ** 2)
        samples.append(rng.choice(grid, size=5000, p=w / w.sum()))
    q, f, counts = analysis.wham(samples, centres, 20.0, bins=30, value_range=(-1.7, 1.7))
    true = 3 * (q ** 2 - 1) ** 2
    well = counts >= 500      # relative count error <= 4.5 %: F error <= 0.05 kT per bin (1 sigma)
    assert well.sum() >= 20
    diff = (f - true)[well]
    # Binning smears F by F'' dq^2 / 24 <= 0.04 kT here; 0.2 kT is beyond 3 sigma of the counts plus that.
    assert np.max(np.abs(diff - diff.mean())) < 0.2
    with pytest.raises(ValueError, match="one array of samples per window"):
        analysis.wham(samples[:-1], centres, 20.0)


def _ellipsoid(semi=(3.0, 2.0, 1.2), offset=(7.0, -3.0, 11.0)):
    v, t = mesh.icosphere(2)
    rng = np.random.default_rng(3)
    return v * semi + offset + 0.05 * rng.standard_normal(v.shape), t


@pytest.mark.parametrize("platform", ["Reference", "CPU"])
def test_asphericity_restraint_energy_and_forces(platform):
    x, _ = _ellipsoid()
    system = openmm.System()
    for _ in x:
        system.addParticle(2.5)
    k, target = 37.5, 0.31
    force = builders.asphericity_restraint(range(len(x)), target, k, centre=(6.0, -2.0, 10.0))
    system.addForce(force)
    context = openmm.Context(system, openmm.VerletIntegrator(0.001), openmm.Platform.getPlatformByName(platform))
    context.setPositions(x)
    state = context.getState(getEnergy=True, getForces=True)
    alpha = analysis.asphericity(x)
    energy = state.getPotentialEnergy().value_in_unit(openmm.unit.kilojoule_per_mole)
    assert energy == pytest.approx(0.5 * k * (alpha - target) ** 2, rel=1e-9)
    assert builders.asphericity_from_sums(force.getCollectiveVariableValues(context), len(x)) == \
        pytest.approx(alpha, rel=1e-12)
    forces = state.getForces(asNumpy=True).value_in_unit(openmm.unit.kilojoule_per_mole / openmm.unit.nanometer)
    h = 1e-5
    for i, axis in ((0, 0), (5, 1), (40, 2)):
        energies = []
        for sign in (1, -1):
            y = x.copy()
            y[i, axis] += sign * h
            energies.append(0.5 * k * (analysis.asphericity(y) - target) ** 2)
        # Central differences: error ~ h^2 E''' ; relative 1e-6 is far above it and far below a wrong factor.
        assert forces[i, axis] == pytest.approx(-(energies[0] - energies[1]) / (2 * h), rel=1e-5, abs=1e-9)
    context.setParameter("k_alpha", 0.0)
    assert context.getState(getEnergy=True).getPotentialEnergy().value_in_unit(
        openmm.unit.kilojoule_per_mole) == pytest.approx(0.0, abs=1e-12)


def test_asphericity_restraint_rejects_bad_input():
    with pytest.raises(ValueError, match="target"):
        builders.asphericity_restraint(range(10), 1.5, 10.0)
    with pytest.raises(ValueError, match="stiffness"):
        builders.asphericity_restraint(range(10), 0.5, -1.0)
    with pytest.raises(ValueError, match="at least 3 distinct"):
        builders.asphericity_restraint([1, 1, 2], 0.5, 1.0)
    with pytest.raises(ValueError, match="particles"):
        builders.asphericity_restraint([0, -1, 2], 0.5, 1.0)


def test_shape_model_deterministic_limits():
    grid = np.linspace(0, 1, 11)
    flat = np.zeros_like(grid)
    # B > 1: theta relaxes to the steady tank-treading angle (1/2) arccos(1/B).
    _, _, theta = analysis.shape_model(grid, flat, 1.3, 0.4, 0.0, 60.0, A=0.0, B=(1.25, 0.0), noise=False)
    assert theta[-1] == pytest.approx(0.5 * math.acos(1 / 1.25), abs=1e-6)
    # B < 1: tumbling; the period of dtheta/dt = (g/2)(-1 + B cos 2 theta) is 2 pi / (g sqrt(1 - B^2)) per turn pi.
    g, b = 2.0, 0.6
    t, _, theta = analysis.shape_model(grid, flat, g, 0.4, 0.0, 20.0, A=0.0, B=(b, 0.0), noise=False, every=1)
    period = 2 * math.pi / (g * math.sqrt(1 - b * b))
    # The times at which theta passes -pi, -2 pi, ...: one period apart (Euler steps of 1e-3 tau: error ~1e-3).
    passes = [np.interp(k * math.pi, -theta, t) for k in range(1, int(-theta[-1] / math.pi) + 1)]
    assert len(passes) >= 4
    assert np.diff(passes) == pytest.approx(period, rel=2e-3)
    # Without flow alpha slides down dF/dalpha: zeta dalpha/dt = -F' with F = c (alpha - a0)^2: exponential decay.
    c, a0, zeta = 4.0, 0.3, 50.0
    t, alpha, _ = analysis.shape_model(grid, c * (grid - a0) ** 2, 0.0, 0.7, 0.0, 5.0, zeta=zeta, dt=1e-4,
                                       noise=False)
    # F' is piecewise constant between grid points (linear F per segment of 0.1): compare with a tolerance of
    # the grid's resolution of the force, c * 0.1 / zeta * t.
    expected = a0 + 0.4 * np.exp(-2 * c / zeta * t)
    assert np.max(np.abs(alpha - expected)) < 0.02


def test_shape_model_equilibrium_fluctuations_and_fit():
    grid = np.linspace(0, 1, 101)
    curvature = 60.0
    free = 0.5 * curvature * (grid - 0.5) ** 2
    _, alpha, _ = analysis.shape_model(grid, free, 0.0, 0.5, 0.0, 400.0, seed=11)
    # Fluctuation-dissipation: var = (kT/kappa) / F'' = 0.05 / 60. Correlation time zeta / F'' = 1.67 tau, so
    # about 120 independent samples: relative standard error of the variance sqrt(2/120) = 0.13; 3 sigma: 0.39.
    assert alpha.var() == pytest.approx(0.05 / curvature, rel=0.39)
    # The fit recovers the model's own parameters within 3 of its standard errors.
    t, alpha, theta = analysis.shape_model(grid, free, 2.0, 0.3, 0.2, 60.0, seed=5)
    fit = analysis.fit_shape_model(t, alpha, theta, 2.0, grid, free)
    for name, true in (("zeta", 100.0), ("A", 12.0), ("B0", 1.1), ("B1", -0.17)):
        assert abs(fit[name] - true) < 3 * fit[name + "_error"], (name, fit)
