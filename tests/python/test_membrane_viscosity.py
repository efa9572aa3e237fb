"""The membrane-viscosity measurements: the toroidal fields they drive and project on, and the forced method
end to end (scripts/calibrate_membrane_viscosity_forced.py) against the shipped calibration."""
import importlib.util
import json
import math
import os

import numpy as np
import pytest

from openmmvesicle import analysis, calibration

SCRIPTS = os.path.join(os.path.dirname(__file__), "..", "..", "scripts")


def _script(name):
    spec = importlib.util.spec_from_file_location(name, os.path.join(SCRIPTS, name + ".py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _sphere_points(n, radius, seed=1):
    """n random points on a sphere about the origin, in antipodal pairs (their centroid is the origin)."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(n // 2, 3))
    p = radius * p / np.linalg.norm(p, axis=1)[:, None]
    return np.concatenate([p, -p])


def test_toroidal_fields_are_tangential_and_the_forcing_field_is_a_differential_rotation():
    radius = 3.7
    x = _sphere_points(4000, radius) + np.array([1.0, -2.0, 0.5])     # any centre: fields are about the centroid
    m = np.ones(len(x))
    r = x - x.mean(axis=0)
    n = r / np.linalg.norm(r, axis=1)[:, None]
    for l in (1, 2):
        T = analysis.toroidal_fields(x, m, l, radius)
        assert T.shape == (2 * l + 1, len(x), 3)
        assert np.abs(np.einsum("kij,ij->ki", T, n)).max() < 1e-12          # tangential
    T = analysis.toroidal_fields(x, m, 2, radius)[4]                        # 3z^2 - r^2: what the forcing drives
    rr = np.linalg.norm(r, axis=1)
    expected = 6 * r[:, 2:3] * np.column_stack([r[:, 1], -r[:, 0], np.zeros(len(r))]) / (rr[:, None] * radius ** 2)
    np.testing.assert_allclose(T, expected, atol=1e-12)
    # It turns the two hemispheres in opposite senses: no net torque (well sampled: within 4 sigma of zero).
    torque = np.cross(r, T).sum(axis=0)
    sigma = np.sqrt((np.cross(r, T) ** 2).sum(axis=0))
    assert np.all(np.abs(torque) < 4 * sigma)


def test_amplitudes_of_a_rigid_rotation_and_of_the_driven_mode():
    radius = 5.0
    x = _sphere_points(3000, radius, seed=2)
    m = np.full(len(x), 2.5)                                            # non-unit masses: the projection is weighted
    omega = np.array([0.0, 0.0, 0.3])
    v = np.cross(omega, x) + 0.7                                        # plus a uniform drift, which is removed
    a1 = analysis.toroidal_amplitudes(x, v, m, 1, radius)
    assert a1[2] == pytest.approx(-omega[2] * radius ** 2, rel=1e-12)
    # the x and y fields are orthogonal to the z one only on average over random points: their overlap is
    # O(1/sqrt(N)) (bound: 5 / sqrt(N))
    assert np.abs(a1[:2]).max() < 5 / math.sqrt(len(x)) * omega[2] * radius ** 2
    T = analysis.toroidal_fields(x, m, 2, radius)[4]
    a2 = analysis.toroidal_amplitudes(x, 0.42 * T, m, 2, radius)
    # exact but for the centre-of-mass velocity of 0.42 T, which the projection removes: O(1/N) (bound: 10 / N)
    assert a2[4] == pytest.approx(0.42, rel=10 / len(x))


def test_forced_method_measures_the_calibrated_viscosity_and_resumes(tmp_path):
    """A membrane without solvent at 10 flips per bond per ps, driven for 6 x 12.5 ps (after 25 ps left out) at two
    Langevin frictions (0.3/ps and 1.5/ps: the method subtracts it exactly), gives the shipped forced/none eta_mb
    within 4 sigma (sigma: the standard error of the mean over the 6 pieces, about 6 %, and the table's error);
    an unfinished run resumes from its pieces."""
    forced = _script("calibrate_membrane_viscosity_forced")
    table, _ = calibration.membrane_viscosity_table(method="forced", medium="none")
    k = np.nonzero(table["flip_rate_per_ps"] == 10)[0][0]
    reference, reference_error = table["eta_mb"][k], table["eta_mb_error"][k]
    results = []
    for friction in (0.3, 1.5):
        directory = str(tmp_path / ("f%g" % friction))
        common = ["--medium", "none", "--rates", "10", "--directory", directory, "--piece-ps", "12.5",
                  "--equilibrate", "10", "--friction", str(friction)]
        forced.main(common + ["--pieces", "4"])
        run = os.path.join(directory, "none", "rate10_seed1")
        assert json.load(open(os.path.join(run, "run.json")))["pieces"] == 4
        first = os.path.getmtime(os.path.join(run, "piece_3.npz"))
        forced.main(common + ["--pieces", "8"])                        # extends: pieces 4 to 7 only
        assert json.load(open(os.path.join(run, "run.json")))["pieces"] == 8
        assert os.path.getmtime(os.path.join(run, "piece_3.npz")) == first
        assert sorted(os.listdir(run)) == sorted(["checkpoint.chk", "run.json"] +
                                                 ["piece_%d.npz" % k for k in range(8)])
        args = forced.argparse.Namespace(directory=directory, medium="none", seeds=[1], skip=2)
        result = forced.analyse_rate(args, 10.0)
        assert result["blocks"] == 6 and 0.97 < result["tkin"] < 1.05
        results.append(result)
        sigma = math.hypot(result["eta_error"], reference_error)
        assert abs(result["eta"] - reference) < 4 * sigma, (friction, result["eta"], result["eta_error"], reference)
    a, b = results
    assert abs(a["eta"] - b["eta"]) < 4 * math.hypot(a["eta_error"], b["eta_error"])


def test_toroidal_mode_friction_and_selected_fields():
    """l = 1 is a rigid rotation: the membrane does not damp it, and the solvent's friction 3 eta0 / R per area is
    Stokes' torque 8 pi eta0 R^3 Omega (torque = friction x integral of (R sin theta)^2 dA = friction 8 pi R^4 / 3).
    l = 2: 4 eta_mb / R^2 + 5 eta0 / R. A selected field is the same as the one of the full set."""
    from openmmvesicle import flows
    eta0, radius, omega = 2.3, 4.1, 0.7
    assert flows.toroidal_mode_friction(1, radius, membrane_viscosity=50.0) == 0.0
    torque = flows.toroidal_mode_friction(1, radius, solvent_viscosity=eta0) * omega * 8 * math.pi * radius ** 4 / 3
    assert torque == pytest.approx(8 * math.pi * eta0 * radius ** 3 * omega, rel=1e-12)
    assert flows.toroidal_mode_friction(2, radius, 3.0, eta0) == pytest.approx(4 * 3.0 / radius ** 2 + 5 * eta0 / radius)
    with pytest.raises(ValueError):
        flows.toroidal_mode_friction(0, radius)
    x = _sphere_points(200, radius, seed=3)
    m = np.ones(len(x))
    np.testing.assert_array_equal(analysis.toroidal_fields(x, m, 2, radius, harmonics=[4])[0],
                                  analysis.toroidal_fields(x, m, 2, radius)[4])
