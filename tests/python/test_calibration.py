"""The membrane viscosity calibration shipped with the package (openmmvesicle.calibration)."""
import math

import numpy as np
import pytest

from openmmvesicle import calibration

R_SPHERE = 5.8308          # the calibration sphere's radius (nm): eta_star = eta_mb / (8.70 R)


def _usable(method, medium):
    table, _ = calibration.membrane_viscosity_table(method=method, medium=medium)
    ok = (table["flip_rate_per_ps"] > 0) & (table["resolved"] > 0)
    return table, ok


def test_table_is_complete_and_fewer_flips_are_more_viscous():
    table, notes = calibration.membrane_viscosity_table()
    for column in ("method", "medium", "flip_rate_per_ps", "attempts_per_bond", "interval_steps", "dt_ps", "eta_mb",
                   "eta_mb_error", "eta_star", "eta_star_error", "acceptance", "resolved"):
        assert column in table
    assert any("calibrate_membrane_viscosity.py" in line for line in notes)          # how each was made
    assert any("calibrate_membrane_viscosity_forced.py" in line for line in notes)
    assert set(zip(table["method"], table["medium"])) >= set(calibration.METHODS)
    np.testing.assert_allclose(table["eta_star"], table["eta_mb"] / (8.70 * R_SPHERE), rtol=2e-3)
    # The rate is what the flip parameters give: attempts per bond per pass / (interval * dt).
    np.testing.assert_allclose(table["flip_rate_per_ps"],
                               table["attempts_per_bond"] / (table["interval_steps"] * table["dt_ps"]), rtol=1e-4)
    for method, medium in calibration.METHODS:
        sub, ok = _usable(method, medium)
        assert ok.sum() >= 3, (method, medium)
        rate, eta, error = sub["flip_rate_per_ps"][ok], sub["eta_mb"][ok], sub["eta_mb_error"][ok]
        assert np.all(np.diff(rate) > 0) and np.all(eta > 0) and np.all(error >= 0)
        # Physics (docs/model.md section 1): fewer flips, more viscous, by more than the combined errors.
        assert eta[0] - eta[-1] > 2 * math.hypot(error[0], error[-1])
        if method == "forced":
            assert np.all(error <= 0.15 * eta)      # the bound on every calibrated point


def test_the_methods_agree_where_they_overlap():
    """Forced and relaxation without solvent measure the same membrane: where both are usable their eta_mb agree
    within 2.5 combined sigma (a missing factor, e.g. 4 for l(l+1) - 2, would be many sigma off)."""
    forced, fok = _usable("forced", "none")
    relax, rok = _usable("relaxation", "none")
    common = np.intersect1d(forced["flip_rate_per_ps"][fok], relax["flip_rate_per_ps"][rok])
    assert len(common) >= 2
    for rate in common:
        f = np.nonzero(forced["flip_rate_per_ps"] == rate)[0][0]
        r = np.nonzero(relax["flip_rate_per_ps"] == rate)[0][0]
        sigma = math.hypot(forced["eta_mb_error"][f], relax["eta_mb_error"][r])
        assert abs(forced["eta_mb"][f] - relax["eta_mb"][r]) < 2.5 * sigma, rate
    # The solvent adds (its collisions with the vertices) and never takes away: at equal rate the in-solvent
    # membrane is at least as viscous as the bare one, within 3 sigma.
    solvent, sok = _usable("forced", "solvent")
    for rate in np.intersect1d(forced["flip_rate_per_ps"][fok], solvent["flip_rate_per_ps"][sok]):
        f = np.nonzero(forced["flip_rate_per_ps"] == rate)[0][0]
        s = np.nonzero(solvent["flip_rate_per_ps"] == rate)[0][0]
        assert solvent["eta_mb"][s] > forced["eta_mb"][f] - 3 * math.hypot(solvent["eta_mb_error"][s],
                                                                           forced["eta_mb_error"][f])


def test_the_default_calibration_covers_the_papers_range():
    """Figure 2 of the paper uses eta*_mb = 1.62; its phase diagram reaches 3 (eta0 = 8.70, R0 = 5.7)."""
    for eta_star in (0.5, 1.62, 3.0):
        rate = calibration.flip_rate(eta_star, 8.70, 5.7)
        assert calibration.membrane_viscosity(rate, 8.70, 5.7) == pytest.approx(eta_star, rel=1e-9)


def test_flip_rate_inverts_membrane_viscosity():
    eta0, r0 = 8.70, 5.7
    for method, medium in calibration.METHODS:
        table, ok = _usable(method, medium)
        rates, eta = table["flip_rate_per_ps"][ok], table["eta_mb"][ok]
        stop = 1                                   # up to the floor, where eta_mb stops falling
        while stop < len(eta) and eta[stop] < eta[stop - 1]:
            stop += 1
        for rate in np.geomspace(rates[0], rates[stop - 1], 7):
            eta_star = calibration.membrane_viscosity(rate, eta0, r0, method, medium)
            assert calibration.flip_rate(eta_star, eta0, r0, method, medium) == pytest.approx(rate, rel=1e-9)
        # At a measured point the interpolation returns the measurement.
        k = stop // 2
        assert calibration.membrane_viscosity(rates[k], method=method, medium=medium) == pytest.approx(
            table["eta_mb"][ok][k], rel=1e-12)
    table, ok = _usable("forced", "solvent")
    rate = table["flip_rate_per_ps"][ok][1]
    with pytest.raises(ValueError, match="outside the calibrated range"):      # below the floor
        calibration.flip_rate(0.5 * table["eta_mb"][ok].min() / (eta0 * r0), eta0, r0)
    attempts, interval = calibration.bond_flips(calibration.membrane_viscosity(rate, eta0, r0), eta0, r0, 0.005, 10)
    assert interval == 10 and attempts / (10 * 0.005) == pytest.approx(rate, rel=1e-9)


def test_outside_the_calibrated_range_raises():
    table, ok = _usable("forced", "solvent")
    rates = table["flip_rate_per_ps"][ok]
    with pytest.raises(ValueError, match="outside the calibrated range"):
        calibration.membrane_viscosity(rates[-1] * 10)
    with pytest.raises(ValueError, match="outside the calibrated range"):
        calibration.membrane_viscosity(rates[0] / 10)
    relax, rok = _usable("relaxation", "none")
    unresolved = relax["flip_rate_per_ps"][~rok & (relax["flip_rate_per_ps"] > 0)]
    if len(unresolved):
        with pytest.raises(ValueError, match="outside the calibrated range"):   # measured, not told from a solid
            calibration.membrane_viscosity(unresolved.min(), method="relaxation", medium="none")
    with pytest.raises(ValueError, match="outside the calibrated range"):
        calibration.flip_rate(1e6, 8.7, 5.7)
    with pytest.raises(ValueError, match="outside the calibrated range"):
        calibration.flip_rate(1e-6, 8.7, 5.7)
    with pytest.raises(ValueError, match="> 0"):
        calibration.flip_rate(1.0, -8.7, 5.7)
    with pytest.raises(ValueError, match="no calibration for method"):
        calibration.flip_rate(1.0, 8.7, 5.7, method="guess")
