"""The membrane viscosity calibration shipped with the package (openmmvesicle.calibration)."""
import math

import numpy as np
import pytest

from openmmvesicle import calibration


def test_table_is_complete_and_fewer_flips_are_more_viscous():
    table, notes = calibration.membrane_viscosity_table()
    for column in ("flip_rate_per_ps", "attempts_per_bond", "interval_steps", "dt_ps", "eta_mb", "eta_mb_error",
                   "eta_star", "eta_star_error", "acceptance", "resolved"):
        assert column in table
    assert any("calibrate_membrane_viscosity.py" in line for line in notes)   # how it was made
    rate = table["flip_rate_per_ps"]
    assert np.all(np.diff(rate) > 0) and len(rate[rate > 0]) >= 4
    np.testing.assert_allclose(table["eta_star"], table["eta_mb"] / (8.70 * 5.8308), rtol=2e-3)
    # The rate is what the flip parameters give: attempts per bond per pass / (interval * dt).
    np.testing.assert_allclose(rate, table["attempts_per_bond"] / (table["interval_steps"] * table["dt_ps"]),
                               rtol=1e-6)
    fluid = (rate > 0) & (table["resolved"] > 0)
    assert fluid.sum() >= 3
    eta, error = table["eta_mb"][fluid], table["eta_mb_error"][fluid]
    assert np.all(eta > 0) and np.all(error >= 0)
    # Physics (physics.md section 1): fewer flips, more viscous. Between the slowest and the fastest measured
    # rate the viscosity must fall by more than the combined errors.
    assert eta[0] - eta[-1] > 2 * math.hypot(error[0], error[-1])


def test_flip_rate_inverts_membrane_viscosity():
    table, _ = calibration.membrane_viscosity_table()
    eta0, r0 = 8.70, 5.7
    fluid = (table["flip_rate_per_ps"] > 0) & (table["resolved"] > 0)
    rates = table["flip_rate_per_ps"][fluid]
    for rate in np.geomspace(rates[0], rates[-1], 7):
        eta_star = calibration.membrane_viscosity(rate, eta0, r0)
        assert calibration.flip_rate(eta_star, eta0, r0) == pytest.approx(rate, rel=1e-9)
    # At a measured point the interpolation returns the measurement.
    k = len(rates) // 2
    assert calibration.membrane_viscosity(rates[k]) == pytest.approx(table["eta_mb"][fluid][k], rel=1e-12)
    attempts, interval = calibration.bond_flips(calibration.membrane_viscosity(rates[k], eta0, r0), eta0, r0, 0.005, 10)
    assert interval == 10 and attempts / (10 * 0.005) == pytest.approx(rates[k], rel=1e-9)


def test_outside_the_calibrated_range_raises():
    table, _ = calibration.membrane_viscosity_table()
    rates = table["flip_rate_per_ps"][table["resolved"] > 0]
    with pytest.raises(ValueError, match="outside the calibrated range"):
        calibration.membrane_viscosity(rates[-1] * 10)
    with pytest.raises(ValueError, match="outside the calibrated range"):
        calibration.membrane_viscosity(0.3)                # measured, but not told apart from a solid
    with pytest.raises(ValueError, match="outside the calibrated range"):
        calibration.flip_rate(1e6, 8.7, 5.7)
    with pytest.raises(ValueError, match="> 0"):
        calibration.flip_rate(1.0, -8.7, 5.7)
