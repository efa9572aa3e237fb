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
    assert row["motion"] == "tank-treading" and row["final_shape"] == "discocyte" and row["tumbled"] == 0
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
    assert row["tumbled"] == 1      # but it did tumble on the way


def test_describe_what_classify_motion_leaves_open():
    t = np.linspace(0, 8, 321)
    # Less than a full half turn (2.6 rad), ending inside the last third at a new steady angle: the long axis
    # passed through the gradient direction (theta = -pi/2), so it tumbled (items 3 and 5 at eta*_mb = 2.4, 3).
    turn = np.clip((t - 5.5) / 1.0, 0, 1) * -2.6 + 0.05
    theta = (turn + math.pi / 2) % math.pi - math.pi / 2
    row = paper.describe(t, np.where(t < 5.5, 0.7, 0.3), theta)
    assert row["motion"] == "tumbling"
    # A mean angle that drifts by 0.4 rad over the last third while the shape changes, never near +-pi/2:
    # tank-treading, with the drift reported.
    drift = 0.05 + 0.4 * np.clip((t - 8 * 2 / 3) / (8 / 3), 0, 1)
    row = paper.describe(t, np.full(len(t), 0.3), drift)
    assert row["motion"] == "tank-treading"
    assert row["theta_drift"] == pytest.approx(0.4, abs=0.02)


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


def _finished(directory, point, files):
    """A finished sweep point: its row in results.csv and its files in its folder."""
    from openmmvesicle import sweep
    folder = os.path.join(directory, sweep._folder(point))
    os.makedirs(folder, exist_ok=True)
    for name, text in files.items():
        with open(os.path.join(folder, name), "w") as f:
            f.write(text)
    import csv
    path = os.path.join(directory, "results.csv")
    new = not os.path.exists(path)
    with open(path, "a", newline="") as f:
        w = csv.writer(f)
        if new:
            w.writerow(["point", "taus"])
        w.writerow([sweep.point_key(point), point["taus"]])


def test_continue_shorter_copies_the_longest_shorter_run(tmp_path):
    from openmmvesicle import sweep
    base = {"vesicle": "rbc", "vm_tau_over_rcap": 1.5, "seed": 3}
    _finished(str(tmp_path), dict(base, taus=5.0), {"run.chk": "five", "trace.csv": "t5"})
    _finished(str(tmp_path), dict(base, taus=10.0), {"run.chk": "ten", "trace.csv": "t10", "axes.csv": "a10"})
    _finished(str(tmp_path), dict(base, seed=4, taus=20.0), {"run.chk": "other seed"})
    _finished(str(tmp_path), dict(base, taus=40.0), {"run.chk": "longer"})
    longer = dict(base, taus=30.0)
    folder = os.path.join(str(tmp_path), sweep._folder(longer))
    os.makedirs(folder)
    assert paper.continue_shorter(dict(longer, directory=folder)) == 10.0
    assert open(os.path.join(folder, "run.chk")).read() == "ten"
    assert open(os.path.join(folder, "axes.csv")).read() == "a10"
    # Once it has its own checkpoint it is never overwritten.
    with open(os.path.join(folder, "run.chk"), "w") as f:
        f.write("own")
    assert paper.continue_shorter(dict(longer, directory=folder)) == 0.0
    assert open(os.path.join(folder, "run.chk")).read() == "own"
    # Nothing shorter of the same point: a fresh start.
    fresh = dict(base, vm_tau_over_rcap=2.0, taus=30.0)
    folder = os.path.join(str(tmp_path), sweep._folder(fresh))
    os.makedirs(folder)
    assert paper.continue_shorter(dict(fresh, directory=folder)) == 0.0
    assert os.listdir(folder) == []
    # From another sweep's folder (``source``): the same point's shorter run there.
    elsewhere = tmp_path / "elsewhere"
    os.makedirs(str(elsewhere))
    folder = os.path.join(str(elsewhere), sweep._folder(longer))
    os.makedirs(folder)
    assert paper.continue_shorter(dict(longer, directory=folder), source=str(tmp_path)) == 10.0
    assert open(os.path.join(folder, "run.chk")).read() == "ten"


def test_item6_takes_the_longest_run_of_each_point():
    import item6_capillary
    rows = [{"vesicle": "fluid", "vm_tau_over_rcap": "1.0", "seed": "3", "taus": "10.0", "final_shape": "discocyte"},
            {"vesicle": "fluid", "vm_tau_over_rcap": "1.0", "seed": "3", "taus": "30.0", "final_shape": "prolate"},
            {"vesicle": "rbc", "vm_tau_over_rcap": "1.0", "seed": "3", "taus": "10.0", "final_shape": "discocyte"}]
    best = item6_capillary.longest(rows)
    assert sorted((r["vesicle"], r["taus"], r["final_shape"]) for r in best) == [
        ("fluid", "30.0", "prolate"), ("rbc", "10.0", "discocyte")]


def test_contrast_table_takes_the_membrane_term_from_the_lambda_one_runs():
    # Synthetic runs of the viscosity-contrast study: at lambda = 1 two seeds tank-tread at the Keller-Skalak angle
    # of their axes for a known membrane term X = 0.6; the table recovers X, gives back their angle, predicts the
    # angle at lambda = 2 for that shape, and lambda_c where B = 1; the error is the seeds' spread.
    import contrast
    from openmmvesicle import analysis
    axes = (1.7, 1.0, 0.95)
    theta1 = analysis.keller_skalak_angle(*axes, membrane=0.6)
    rows = [{"collision": "SRD", "viscosity_ratio": "1.0", "seed": str(s), "motion": "tank-treading", "settled": "1",
             "inclination_mean": str(theta1 + d), "inclination_error": "0.01", "inclination_std": "0.02",
             "a1": str(axes[0]), "a2": str(axes[1]), "a3": str(axes[2])} for s, d in ((1, 0.0), (2, 0.0))]
    rows.append({"collision": "SRD", "viscosity_ratio": "2.0", "seed": "1", "motion": "tank-treading", "settled": "0",
                 "inclination_mean": "0.1", "inclination_error": "0.01", "inclination_std": "0.03",
                 "a1": str(axes[0]), "a2": str(axes[1]), "a3": str(axes[2])})
    table = {r["viscosity_ratio"]: r for r in contrast.table(rows)}
    assert table[1.0]["membrane_term"] == pytest.approx(0.6, abs=1e-4)
    assert table[1.0]["theta_keller_skalak"] == pytest.approx(theta1, abs=1e-4)
    assert table[1.0]["theta_error"] == pytest.approx(0.0, abs=1e-12) and table[1.0]["seeds"] == 2
    assert table[2.0]["theta_keller_skalak"] == pytest.approx(
        analysis.keller_skalak_angle(*axes, viscosity_ratio=2.0, membrane=0.6), abs=1e-4)
    assert table[2.0]["theta_error"] == 0.01      # one seed: its block error
    assert table[1.0]["lambda_c_keller_skalak"] == pytest.approx(
        analysis.keller_skalak_critical_ratio(*axes, membrane=0.6), abs=1e-3)


def test_contrast_membrane_term_is_zero_for_an_angle_above_the_one_without_membrane_viscosity():
    # X >= 0 can only lower theta: a lambda = 1 run at or above the X = 0 angle gets X = 0 (the best X >= 0), one
    # below it the X that reproduces it, and theta <= 0 none.
    import contrast
    from openmmvesicle import analysis
    axes = {"a1": "1.7", "a2": "1.0", "a3": "0.95"}
    top = analysis.keller_skalak_angle(1.7, 1.0, 0.95, membrane=0.0)
    assert contrast.membrane_term(dict(axes, inclination_mean=str(top + 0.02))) == 0.0
    below = analysis.keller_skalak_angle(1.7, 1.0, 0.95, membrane=0.3)
    assert contrast.membrane_term(dict(axes, inclination_mean=repr(below))) == pytest.approx(0.3, abs=1e-9)
    assert math.isnan(contrast.membrane_term(dict(axes, inclination_mean="-0.05")))


def test_contrast_ratios_of_the_command_line_name_one_folder_per_lambda():
    # "4" and "4.0" are one sweep point (the default list's 4), a fractional lambda stays as it is.
    import contrast
    from openmmvesicle import sweep
    assert contrast.ratio("4.0") == 4 and isinstance(contrast.ratio("4.0"), int)
    assert sweep.point_key({"viscosity_ratio": contrast.ratio("4.0")}) == sweep.point_key({"viscosity_ratio": 4})
    assert contrast.ratio("2.5") == 2.5


def test_drive_fit_recovers_a_known_line_from_the_runs_below_the_alpha_limit():
    # Rows on d alpha/dt = 0.27 X - 0.09 with a scatter of 0.01: the fit gives the line within 4 of its standard
    # errors; a row with alpha above the limit (far off the line) is left out.
    import causes
    rng = np.random.default_rng(5)
    rows = [{"drive": x, "alpha_rate": 0.27 * x - 0.09 + 0.01 * rng.standard_normal(), "alpha_mean": 0.2}
            for x in np.linspace(0.1, 2.0, 12)]
    rows.append({"drive": 2.5, "alpha_rate": 5.0, "alpha_mean": causes.DRIVE_ALPHA + 0.1})
    slope, se, intercept, ie, n = causes.drive_fit(rows)
    assert n == 12
    assert abs(slope - 0.27) < 4 * se and abs(intercept + 0.09) < 4 * ie
    assert se < 0.02 and ie < 0.02


def test_an_umbrella_window_with_a_ramp_moves_its_centre_from_the_start_to_alpha0(tmp_path):
    # A window pulled from the discocyte (alpha 0.17) to alpha0 = 0.45 with the centre ramped over the first 2000 of
    # the 10^4 steps (one chunk; the discarded fifth): at the end the umbrella sits at alpha0, and the shape has
    # followed it (stiffness 20000: sqrt(kT / k) puts the thermal spread of alpha at 0.007, so the samples lie far
    # above the start).
    point = {"start_shape": "discocyte", "alpha0": 0.45, "stiffness": 20000.0, "steps": 10000, "sample_every": 100,
             "seed": 3, "ramp": 2000}
    with pytest.raises(ValueError, match="ramp"):
        paper.equilibrium_task(dict(point, ramp=2100, directory=str(tmp_path / "too_long")))
    os.makedirs(tmp_path / "ramped")
    row = paper.equilibrium_task(dict(point, directory=str(tmp_path / "ramped")))
    import openmm
    with open(tmp_path / "ramped" / "state.xml") as f:
        state = openmm.XmlSerializer.deserialize(f.read())
    assert state.getParameters()["alpha0"] == pytest.approx(0.45, abs=1e-12)
    assert np.load(tmp_path / "ramped" / "samples.npz")["alpha_start"] == pytest.approx(0.17, abs=0.03)
    assert row["alpha_mean"] > 0.3


def test_free_energy_windows_name_a_ramp_or_a_finer_mesh_only_when_given():
    # The sweep's folders are named by the points' keys: the default windows keep the keys (and so the folders) of
    # the runs already made; a ramp or a mesh of other than 500 vertices adds its own key, hence its own folders.
    import causes
    plain = causes.free_energy_points([0.2, 0.7], [11], 300000)
    assert len(plain) == 4 and all(set(p) == {"start_shape", "alpha0", "stiffness", "steps", "sample_every", "seed"}
                                   for p in plain)
    ramped = causes.free_energy_points([0.7], [12], 300000, ramp=60000, shapes=["discocyte"], vertices=1000)
    assert ramped == [dict(plain[2], seed=12, ramp=60000, vertices=1000)]
    assert causes.window_vertices({"vertices": ""}) == 500 and causes.window_vertices({"vertices": "1000"}) == 1000


def test_item5_threshold_from_the_seeds_prolate_at_each_rate():
    # From the discocyte at eta*_mb = 1.62: 0 of 3 seeds prolate at 1.5, 3 of 3 at 2.0 and 1 of 1 at 2.5: the
    # fraction crosses 1/2 half-way between 1.5 and 2.0, the error the half spacing; a rate's error is
    # Agresti-Coull's (0 of 3: q = 2/7, sqrt(q (1 - q) / 7)). One seed only (eta*_mb = 0.4) gives no threshold,
    # and the runs from the prolate do not count.
    import item5_phase_diagram
    rows = [{"eta_mb_star": "1.62", "shear_rate_star": g, "seed": s, "start_shape": "discocyte",
             "final_shape": shape} for g, shape in (("1.5", "discocyte"), ("2.0", "prolate")) for s in ("3", "4", "5")]
    rows += [{"eta_mb_star": "1.62", "shear_rate_star": "2.5", "seed": "3", "start_shape": "discocyte",
              "final_shape": "prolate"},
             {"eta_mb_star": "1.62", "shear_rate_star": "1.0", "seed": "4", "start_shape": "prolate",
              "final_shape": "prolate"},
             {"eta_mb_star": "0.4", "shear_rate_star": "1.0", "seed": "3", "start_shape": "discocyte",
              "final_shape": "prolate"}]
    (eta, table, crossing, error), = item5_phase_diagram.thresholds(rows)
    assert eta == 1.62
    assert [(g, k, n) for g, k, n, _, _ in table] == [(1.5, 0, 3), (2.0, 3, 3), (2.5, 1, 1)]
    assert table[0][4] == pytest.approx(math.sqrt(2 / 7 * 5 / 7 / 7))
    assert crossing == pytest.approx(1.75) and error == pytest.approx(0.25)


def test_bracket_refuses_a_value_with_both_outcomes():
    # One seed per value: the midpoint between the last kept and the first turned value.
    assert paper.bracket([0.5, 1.0], [1.5, 2.0]) == (1.25, 0.25)
    # Several seeds with both outcomes at 2.0: no bracket (a spread of zero would be claimed otherwise).
    g, dg = paper.bracket([0.5, 1.0, 2.0], [2.0, 2.5])
    assert math.isnan(g) and math.isnan(dg)


def test_item6_counts_the_runs_that_left_the_disc_within_a_fixed_time():
    # Synthetic RBC rows: at 2.0 three 100-tau runs, two left the disc (at 37.5 and 64.5 tau); at 2.5 two 50-tau
    # runs that left it by 43 tau (they count: they left within 100 tau); at 1.5 a 50-tau run that kept the disc
    # (its outcome within 100 tau is not known: left out) and a 100-tau run that left it only at 120 tau, i.e. not
    # within 100 (a longer run's onset).
    import item6_capillary
    row = lambda v, onset, taus, seed: {"vesicle": "rbc", "vm_tau_over_rcap": str(v), "onset_tau": onset,
                                        "taus": str(taus), "taus_simulated": str(taus - 0.05), "seed": str(seed)}
    rows = [row(2.0, "37.5", 100, 4), row(2.0, "64.5", 100, 3), row(2.0, "", 100, 5), row(2.5, "42.75", 50, 3),
            row(2.5, "30.25", 50, 4), row(1.5, "", 50, 3), row(1.5, "120.0", 150, 4),
            dict(row(1.0, "", 100, 3), vesicle="fluid")]
    table, crossing, error = item6_capillary.left_disc(rows, "rbc", 100.0)
    assert [(v, k, n) for v, k, n, _, _ in table] == [(1.5, 0, 1), (2.0, 2, 3), (2.5, 2, 2)]
    # The fraction crosses 1/2 between 1.5 (0) and 2.0 (2/3): at 1.5 + 0.5 * 0.5 / (2/3) = 1.875, +- 0.25.
    assert abs(crossing - 1.875) < 1e-12 and abs(error - 0.25) < 1e-12
    # The window is the length most of the RBC's runs have (three at 100 and three at 50 tau, the longer of the
    # tie; one at 150), not the longest run's 150, which would drop the 100-tau runs that kept the disc.
    assert item6_capillary.counting_time(rows, "rbc") == 100.0
    assert item6_capillary.counting_time(rows + [row(2.0, "", 150, 6)] * 3, "rbc") == 150.0


def test_item3_summary_takes_the_error_from_the_spread_between_seeds():
    # Four seeds of the prolate at eta*_mb = 3: two tank-tread as prolates at theta 0.04 and 0.08 (standard error
    # of their spread: 0.04 / sqrt(2) / sqrt(2) = 0.02), one tank-treads as a discocyte at 0.3 (never averaged with
    # the prolates), one tumbles; one seed of the discocyte keeps its own block error.
    import item3_inclination
    row = lambda shape, eta, seed, motion, theta, error, final: {
        "start_shape": shape, "eta_mb_star": str(eta), "seed": str(seed), "motion": motion,
        "inclination_mean": str(theta), "inclination_error": str(error), "final_shape": final}
    rows = [row("prolate", 3.0, 3, "tank-treading", 0.04, 0.001, "prolate"),
            row("prolate", 3.0, 4, "tumbling", 0.5, 0.4, "discocyte"),
            row("prolate", 3.0, 5, "tank-treading", 0.08, 0.001, "prolate"),
            row("prolate", 3.0, 6, "tank-treading", 0.3, 0.01, "discocyte"),
            row("discocyte", 0.4, 3, "tank-treading", 0.2, 0.013, "discocyte")]
    disc, prol_disc, prol, tumbled = item3_inclination.summary(rows)
    assert (disc["runs"], disc["of"], disc["theta"], disc["theta_error"]) == (1, 1, 0.2, 0.013)
    assert (prol_disc["final_shape"], prol_disc["runs"], prol_disc["theta"]) == ("discocyte", 1, 0.3)
    assert (prol["final_shape"], prol["runs"], prol["of"]) == ("prolate", 2, 4)
    assert prol["theta"] == pytest.approx(0.06) and prol["theta_error"] == pytest.approx(0.02)
    assert (tumbled["final_shape"], tumbled["runs"], tumbled["of"]) == ("tumbling", 1, 4)
    assert math.isnan(tumbled["theta"])


def test_shape_cycles_counts_half_turns_and_returns_from_the_prolate():
    # theta turns by 2.2 pi in all (two half turns, rounded), wrapped into (-pi/2, pi/2) as the reporter gives it;
    # alpha goes prolate (0.75), back to 0.3 at t = 4 and at t = 8, prolate again in between; a dip to 0.45 (above
    # the 0.4 that counts) does not count.
    import causes
    t = np.linspace(0, 10, 1001)
    theta = (0.1 - 0.22 * math.pi * t + math.pi / 2) % math.pi - math.pi / 2
    alpha = np.full(len(t), 0.75)
    alpha[(t > 3.9) & (t < 4.5)] = 0.3
    alpha[(t > 7.95) & (t < 8.5)] = 0.3
    alpha[(t > 6.0) & (t < 6.5)] = 0.45
    alpha[t < 1] = 0.2
    half_turns, returns, when = causes.shape_cycles(t, alpha, theta)
    assert half_turns == 2 and returns == 2 and when == [3.91, 7.96]


def test_item3_takes_the_discocytes_of_the_other_new_setup_sweeps(tmp_path, monkeypatch):
    # Two sweeps: item 5's with a discocyte and a prolate at gamma* = 1 and a discocyte at 2; the orientation
    # runs (no start_shape column: all discocytes) with one at 1. Only the two discocytes at 1 are item 3's, each
    # described again from its own trace (a tank-treading disc at theta 0.2 + 0.1 k for the k-th folder read).
    import csv
    import json
    import item3_inclination

    def write(name, rows):
        os.makedirs(tmp_path / name)
        fields = ["point"] + [k for k in rows[0] if k != "point"]
        with open(tmp_path / name / "results.csv", "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            for r in rows:
                w.writerow(dict(r, point=json.dumps({k: v for k, v in r.items() if k != "motion"})))
    write("item5_new", [{"eta_mb_star": "1.62", "seed": "3", "shear_rate_star": s, "start_shape": shape,
                         "motion": "stale"} for s, shape in (("1.0", "discocyte"), ("1.0", "prolate"),
                                                            ("2.0", "discocyte"))])
    write("causes_orientation", [{"eta_mb_star": "0.4", "seed": "11", "shear_rate_star": "1.0", "motion": "stale"}])
    read = []
    t = np.linspace(0, 20, 401)

    def trace(path):
        read.append(path)
        return t, np.full(len(t), 0.2), np.full(len(t), 0.1 + 0.1 * len(read))
    monkeypatch.setattr(paper, "RUNS", str(tmp_path))
    monkeypatch.setattr(paper, "trace", trace)
    rows = item3_inclination.discocytes_elsewhere(1.0)
    assert [(r["sweep"], r["eta_mb_star"], r["start_shape"], r["motion"]) for r in rows] == [
        ("item5_new", "1.62", "discocyte", "tank-treading"), ("causes_orientation", "0.4", "discocyte", "tank-treading")]
    assert [float(r["inclination_mean"]) for r in rows] == pytest.approx([0.2, 0.3])
    assert all(p.startswith(str(tmp_path / r["sweep"])) for p, r in zip(read, rows))


def test_item3_trend_takes_its_error_from_the_scatter_of_the_runs():
    # theta = 0.25 - 0.05 eta for three seeds at eta 0.4, 1.0, 1.62, each off by -0.01, 0, +0.01: the line through
    # them is exact in its mean, and its slope error is the residual scatter's, s / sqrt(sum (eta - mean)^2) with
    # s^2 = 6 * 0.01^2 / 7. A tumbling run and a run that tank-treads as another shape are not on the line.
    import item3_inclination
    rows = [{"start_shape": "discocyte", "eta_mb_star": str(e), "motion": "tank-treading", "final_shape": "discocyte",
             "inclination_mean": str(0.25 - 0.05 * e + d)} for e in (0.4, 1.0, 1.62) for d in (-0.01, 0.0, 0.01)]
    rows += [{"start_shape": "discocyte", "eta_mb_star": "3.0", "motion": "tumbling", "final_shape": "discocyte",
              "inclination_mean": "0.9"},
             {"start_shape": "discocyte", "eta_mb_star": "3.0", "motion": "tank-treading", "final_shape": "prolate",
              "inclination_mean": "0.9"}]
    line = item3_inclination.trend(rows, "discocyte", "discocyte")
    eta = np.repeat([0.4, 1.0, 1.62], 3)
    assert line["runs"] == 9
    assert line["slope"] == pytest.approx(-0.05) and line["intercept"] == pytest.approx(0.25)
    s = math.sqrt(6 * 0.01 ** 2 / 7)
    assert line["slope_error"] == pytest.approx(s / math.sqrt(((eta - eta.mean()) ** 2).sum()))
    assert item3_inclination.trend(rows, "discocyte", "prolate") is None


def test_keller_skalak_summary_fits_a_free_line_as_well_as_one_through_zero():
    # X / X_c = 0.2 + 0.1 eta exactly at eta 0.4, 1.0, 1.62, 3 (prolates of axis ratio 4.5): the free line gives
    # them back with no scatter (bootstrap errors ~0, correlation 1); the line through zero, fitted to data with
    # an intercept, does not (its slope lies above 0.1).
    import item3_keller_skalak as ks
    r = 4.5
    rows = [{"final_shape": "prolate", "eta_mb_star": str(e), "axis_ratio": str(r),
             "ks_x": str((0.2 + 0.1 * e) * ks.x_critical(r)), "inclination_mean": "0.05", "inclination_error": "0.01",
             "theta_ks0": str(ks.theta_ks0(r))} for e in (0.4, 1.0, 1.62, 3.0)]
    s = ks.summary(rows)["prolate"]
    assert s["free_intercept"] == pytest.approx(0.2) and s["free_slope"] == pytest.approx(0.1)
    assert s["free_slope_error"] < 1e-9 and s["correlation"] == pytest.approx(1.0)
    assert s["slope"] > 0.15


def test_longest_counts_a_continued_run_once_by_its_longest_simulation():
    row = lambda seed, taus, theta: {"eta_mb_star": "1.0", "shear_rate_star": "1.0", "start_shape": "prolate",
                                     "seed": str(seed), "box": "[36, 20, 24]", "taus_simulated": str(taus),
                                     "inclination_mean": str(theta)}
    rows = paper.longest([row(3, 20.0, 0.1), row(3, 12.0, 0.2), row(4, 12.0, 0.3)])
    assert sorted((r["seed"], r["inclination_mean"]) for r in rows) == [("3", "0.1"), ("4", "0.3")]


def test_item5_tumbling_boundary_of_the_prolate_over_eta():
    # From the prolate at gamma* = 1: 0 of 3 tumble at eta 1.62, 2 of 3 at 2.4, 3 of 3 at 3: the fraction crosses
    # 1/2 at 1.62 + (0.5 / (2/3)) * 0.78 = 2.205, error half the spacing 0.39. At gamma* = 2 only one eta*_mb: no
    # boundary; discocyte rows are not counted.
    import item5_phase_diagram
    row = lambda eta, rate, motion, shape="prolate": {"start_shape": shape, "eta_mb_star": str(eta),
                                                      "shear_rate_star": str(rate), "motion": motion}
    rows = ([row(1.62, 1.0, "tank-treading")] * 3 + [row(2.4, 1.0, "tumbling")] * 2 + [row(2.4, 1.0, "tank-treading")]
            + [row(3.0, 1.0, "tumbling")] * 3 + [row(3.0, 2.0, "tumbling")] * 3
            + [row(1.62, 1.0, "tumbling", "discocyte")] * 3)
    (rate, table, crossing, error), = item5_phase_diagram.tumbling_boundaries(rows)
    assert rate == 1.0 and [(e, k, n) for e, k, n, _, _ in table] == [(1.62, 0, 3), (2.4, 2, 3), (3.0, 3, 3)]
    assert crossing == pytest.approx(1.62 + 0.75 * 0.78) and error == pytest.approx(0.39)
    # Counted by "tumbled at some time": two of the tank-treaders at 1.62 tumbled on the way (and end
    # tank-treading); a row without the column is left out.
    ever = [dict(r, tumbled=str(int(r["motion"] == "tumbling"))) for r in rows]
    ever[0]["tumbled"] = ever[1]["tumbled"] = "1"
    ever[2].pop("tumbled")
    (rate, table, crossing, error), = item5_phase_diagram.tumbling_boundaries(ever, ever=True)
    assert [(e, k, n) for e, k, n, _, _ in table] == [(1.62, 2, 2), (2.4, 2, 3), (3.0, 3, 3)]
    assert math.isnan(crossing)


def test_shear_task_reports_a_run_stopped_because_the_box_is_too_small(tmp_path, monkeypatch):
    # The integrator refuses a membrane at the Lees-Edwards boundary, or one too wide for the box: the run's row
    # is its trace so far (a tank-treading discocyte over 3 tau, that would pass the drift test), marked stopped
    # (saying which) and not settled; any other failure is raised.
    import openmm
    trace = tmp_path / "trace.csv"
    with open(trace, "w") as f:
        f.write("step,time_ps,t_over_tau,membrane,asphericity,inclination\n")
        for k in range(1, 61):
            f.write("%d,%g,%g,0,%g,%g\n" % (k, k * 4.0, k * 0.05, 0.2 + 0.001 * (k % 3), 0.3 + 0.001 * (k % 2)))

    class Run:
        def __init__(self, message):
            self.message, self.csv, self.checkpoint, self.tau = message, str(trace), str(tmp_path / "run.chk"), 80.6
            self.parameters = {"flip_rate": 1.0, "R0": 5.8}

        def advance(self):
            raise openmm.OpenMMException(self.message)
    point = {"eta_mb_star": 1.62, "shear_rate_star": 1.0, "start_shape": "prolate", "taus": 20.0, "seed": 4,
             "directory": str(tmp_path)}
    message = "MPCDIntegrator: a membrane reaches the Lees-Edwards boundary (its vertices span z = 0.99 to 17.8 nm)"
    monkeypatch.setattr(paper, "vesicle", lambda shape: None)
    monkeypatch.setattr(paper.runs, "shear", lambda *a, **k: Run(message))
    row = paper.shear_task(point)
    assert row["stopped"] == "the membrane reached the Lees-Edwards boundary" and row["settled"] == 0
    assert row["motion"] == "tank-treading" and row["taus_simulated"] == pytest.approx(3.0)
    message = "MPCDIntegrator: a membrane spans 18.01 nm along y, too much for the periodic box of 20 nm"
    monkeypatch.setattr(paper.runs, "shear", lambda *a, **k: Run(message))
    assert paper.shear_task(point)["stopped"] == "the membrane outgrew the periodic box"
    monkeypatch.setattr(paper.runs, "shear", lambda *a, **k: Run("MPCDIntegrator: a NaN"))
    with pytest.raises(openmm.OpenMMException):
        paper.shear_task(point)


def test_update_shear_phases_keeps_a_run_by_its_longest_simulation(tmp_path, monkeypatch):
    # A run continued from 12 to 20 tau: its 20-tau row replaces the 12-tau one, and a later merge of the 12-tau
    # row alone (another script's sweep that still lists it) does not bring it back.
    import csv
    monkeypatch.setattr(paper, "RESULTS", str(tmp_path))
    row = lambda taus, theta: {"eta_mb_star": "1.62", "shear_rate_star": "1.0", "start_shape": "prolate", "seed": "4",
                               "motion": "tank-treading", "taus_simulated": str(taus), "inclination_mean": str(theta)}
    args = type("Args", (), {"setup": "new"})()
    paper.update_shear_phases([row(12.0, 0.2)], "3", args)
    paper.update_shear_phases([row(12.0, 0.2), row(20.0, 0.1)], "3", args)
    paper.update_shear_phases([row(12.0, 0.2)], "5", args)
    with open(tmp_path / "shear_phases_new.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["taus"], r["inclination_mean"], r["item"]) for r in rows] == [("20.0", "0.1", "3")]
