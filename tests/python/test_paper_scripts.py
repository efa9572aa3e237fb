"""The helpers of examples/paper (the paper's reproduction): a run's row from its trace, the capillary shapes, and
the umbrella integration of item 7, on synthetic series whose answer is known."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples", "paper"))
import paper  # noqa: E402
import item7_free_energy  # noqa: E402


def test_describe_tank_treading_discocyte():
    t = np.linspace(0, 10, 201)
    rng = np.random.default_rng(2)
    theta = 0.3 + 0.02 * rng.standard_normal(len(t))
    alpha = 0.2 + 0.01 * rng.standard_normal(len(t))
    row = paper.describe(t, alpha, theta)
    assert row["motion"] == "tank-treading" and row["final_shape"] == "discocyte"
    # The last third: 67 samples of noise 0.02: the mean within 4 standard errors (0.02 / sqrt(67) each).
    assert row["inclination_mean"] == pytest.approx(0.3, abs=4 * 0.02 / math.sqrt(67))
    assert row["taus_simulated"] == pytest.approx(10.0)


def test_describe_tumbling_prolate_and_a_late_tank_treader():
    t = np.linspace(0, 10, 401)
    theta = (0.5 - 0.8 * t + math.pi / 2) % math.pi - math.pi / 2     # turns by 8 rad: 2.5 half turns
    row = paper.describe(t, np.full(len(t), 0.75), theta)
    assert row["motion"] == "tumbling" and row["final_shape"] == "prolate"
    # A half turn first, then steady: tank-treading at the end (as the paper's fig. 2a).
    late = np.where(t < 4, (0.2 - 0.9 * t + math.pi / 2) % math.pi - math.pi / 2, 0.15)
    row = paper.describe(t, np.where(t < 4, 0.7, 0.2), late)
    assert row["motion"] == "tank-treading" and row["final_shape"] == "discocyte"


def test_classify_capillary():
    n = 30
    one = np.ones(n)
    assert paper.classify_capillary(0.7 * one, 0.95 * one, 0.1 * one, 0.5 * one, 8.0) == ("prolate", 0.5 / 8)
    assert paper.classify_capillary(0.15 * one, 0.1 * one, 0.97 * one, 0.3 * one, 8.0)[0] == "parachute"
    # The shortest axis along the flow but 2 nm (0.25 R) off the axis: not coaxial, not a parachute.
    assert paper.classify_capillary(0.15 * one, 0.1 * one, 0.97 * one, 2.0 * one, 8.0)[0] == "discocyte"
    assert paper.classify_capillary(0.2 * one, 0.9 * one, 0.05 * one, 1.5 * one, 8.0)[0] == "discocyte"


def test_umbrella_integration_of_a_known_free_energy():
    # Stiff windows on F = c (alpha - 0.3)^2 (in kappa): each window's mean sits where F' = k (alpha0 - mean).
    kappa, k, c = 20.0, 20000.0, 50.0            # F in kappa, k in kT: F' in kT is kappa * 2 c (a - 0.3)
    rows = []
    for a0 in np.arange(0.15, 0.451, 0.05):
        mean = (k * a0 + kappa * 2 * c * 0.3) / (k + kappa * 2 * c)
        rows.append({"alpha0": a0, "stiffness": k, "alpha_mean": mean, "alpha_error": 1e-4,
                     "start_shape": "discocyte"})
    alpha, f, fe, force, error, branch = item7_free_energy.integrate(rows)
    exact = c * (alpha - 0.3) ** 2
    exact -= exact[np.argmin(f)]
    # The trapezoidal rule is exact for a linear F': only round-off remains.
    assert np.max(np.abs(f - exact)) < 1e-9
    assert force == pytest.approx(2 * c * (alpha - 0.3), rel=1e-9, abs=1e-9)
