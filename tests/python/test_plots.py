"""Plots write PNG files (Agg backend) from a reporter's CSV, sweep rows and a flow profile."""
import csv

import numpy as np
import pytest

from openmmvesicle import flows, plots


def is_png(path):
    with open(path, "rb") as f:
        return f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_shape_and_angle_from_a_reporter_csv(tmp_path):
    path = tmp_path / "run.csv"
    t = np.linspace(0, 3, 31)
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["step", "time_ps", "t_over_tau", "membrane", "asphericity", "inclination"])
        for k, tk in enumerate(t):
            w.writerow([k, 80 * tk, tk, 0, 0.2 + 0.5 * tk / 3, 0.5 * np.tanh(tk)])
    times, alpha, theta = plots.shape_and_angle(str(path), str(tmp_path / "run.png"))
    assert is_png(tmp_path / "run.png")
    np.testing.assert_allclose(times, t)
    np.testing.assert_allclose(alpha[-1], 0.7)
    with pytest.raises(ValueError, match="no rows for membrane 1"):
        plots.shape_and_angle(str(path), str(tmp_path / "x.png"), membrane=1)


def test_phase_diagram_and_velocity_profile(tmp_path):
    rows = [{"shear_rate_star": g, "eta_mb_star": e, "motion": "tumbling" if e > 2 else "tank-treading",
             "final_shape": "prolate" if g > 1.5 else "discocyte"} for g in (0.5, 2.0) for e in (0.1, 3.0)]
    plots.phase_diagram(rows, str(tmp_path / "phases.png"))
    assert is_png(tmp_path / "phases.png")
    for r, start in zip(rows, ("discocyte", "prolate", "prolate", "discocyte")):
        r["start_shape"] = start
    assert plots.phase_diagram(rows, str(tmp_path / "panels.png"), panels="start_shape") == ["discocyte", "prolate"]
    assert is_png(tmp_path / "panels.png")
    z = np.linspace(-4, 4, 9)
    eta = flows.srd_viscosity(10, 1.0, 1.0, 0.1, np.radians(130))[2]
    plots.velocity_profile(z, 10 * 0.01 * (16 - z ** 2) / (2 * eta), str(tmp_path / "profile.png"),
                           theory=lambda c: 10 * 0.01 * (16 - c ** 2) / (2 * eta))
    assert is_png(tmp_path / "profile.png")


def test_membrane_viscosity_plot(tmp_path):
    """The calibration figure of docs/membrane-viscosity.md: every method of the shipped table drawn, the table returned."""
    table = plots.membrane_viscosity(str(tmp_path / "eta.png"))
    assert is_png(tmp_path / "eta.png")
    assert {"forced", "relaxation"} <= set(table["method"]) and {"none", "solvent"} <= set(table["medium"])


def test_phase_diagram_draws_the_seeds_of_one_point_side_by_side(tmp_path, monkeypatch):
    # Three seeds at (2.0, 1.0) and one at (1.0, 1.0): the three are centred on 2.0, a fifth of the x spacing
    # (0.2) wide, with distinct x; the single one stays at 1.0.
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.axes import Axes
    drawn, scatter = [], Axes.scatter
    monkeypatch.setattr(Axes, "scatter", lambda self, x, y, **kw: (drawn.append((x, y)), scatter(self, x, y, **kw))[1])
    rows = [{"shear_rate_star": 2.0, "eta_mb_star": 1.0, "motion": "tank-treading", "final_shape": s}
            for s in ("discocyte", "prolate", "prolate")]
    rows.append({"shear_rate_star": 1.0, "eta_mb_star": 1.0, "motion": "tank-treading", "final_shape": "discocyte"})
    plots.phase_diagram(rows, str(tmp_path / "seeds.png"))
    xs = sorted(x for x, y in drawn)
    np.testing.assert_allclose(xs, [1.0, 1.9, 2.0, 2.1])
    assert is_png(tmp_path / "seeds.png")
