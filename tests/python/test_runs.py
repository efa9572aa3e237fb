"""runs.shear and runs.capillary give ready Simulations with reporters (smoke runs of a few hundred steps)."""
import os

import pytest

import openmmvesicle
from crosschecks import assert_identical, state_of
from openmmvesicle import builders, io, runs


def command_environment():
    """The environment of a command run in another directory: the package as this test imported it, by absolute path,
    before the rest of PYTHONPATH, which may hold the openmm that the package was built against."""
    package_dir = os.path.dirname(os.path.dirname(os.path.abspath(openmmvesicle.__file__)))
    rest = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    return dict(os.environ, PYTHONPATH=os.pathsep.join([package_dir] + rest))


@pytest.fixture
def small_vesicle(tmp_path):
    v, t = builders.sphere(162)
    path = str(tmp_path / "v.npz")
    io.save_vesicle(path, v, t)
    return path


def test_shear_run_reports_and_summarises(tmp_path, small_vesicle):
    run = runs.shear(0.5, taus=0.2, vesicle=small_vesicle, box=(16, 16, 16), output=str(tmp_path / "s"),
                     mesh_every=100, threads=1)
    import openmm.app
    assert isinstance(run, openmm.app.Simulation)  # a ready Simulation
    assert run.parameters["tau"] == pytest.approx(8.70 * run.parameters["R0"] ** 3 / 20, rel=1e-3)
    run.step(run.steps)
    assert run.integrator.getShearRate() == pytest.approx(0.5 / run.tau)
    summary = run.summary()
    assert summary["rows"] >= 2 and summary["inside_first"] == summary["inside_last"] > 1000
    assert (tmp_path / "s.pvd").exists() and (tmp_path / "s_00000.vtp").exists()


def test_capillary_run_sets_the_mean_velocity(tmp_path, small_vesicle):
    run = runs.capillary(1.0, taus=0.1, radius=6.0, length=20.0, vesicle=small_vesicle, rbc=True,
                         output=str(tmp_path / "c"), threads=1)
    g = run.integrator.getBodyAcceleration()[2]
    # v_m = n m g R^2 / (8 eta0) = R / tau for v_m tau / R = 1.
    assert 10 * g * 36.0 / (8 * run.parameters["eta0"]) == pytest.approx(6.0 / run.tau, rel=1e-12)
    run.step(run.steps)
    assert run.summary()["rows"] >= 1


def test_command_line_help_sweep_and_plot(tmp_path, small_vesicle):
    import subprocess
    import sys
    env = command_environment()
    help_text = subprocess.run([sys.executable, "-m", "openmmvesicle", "--help"], capture_output=True, text=True,
                               check=True, env=env).stdout
    assert "shear" in help_text and "capillary" in help_text and "sweep" in help_text and "plot" in help_text
    directory = str(tmp_path / "sweep")
    out = subprocess.run([sys.executable, "-m", "openmmvesicle", "sweep", "--shear", "0.5", "1.0", "--taus", "0.2",
                          "--vesicle", small_vesicle, "--directory", directory, "--threads", "1"],
                         capture_output=True, text=True, check=True, env=env, cwd=str(tmp_path)).stdout
    from openmmvesicle import sweep
    rows = sweep.load_results(directory)
    assert sorted(float(r["shear"]) for r in rows) == [0.5, 1.0] and all(r["motion"] for r in rows)
    run_csv = [os.path.join(directory, d, "run.csv") for d in sorted(os.listdir(directory)) if "shear=0.5" in d][0]
    subprocess.run([sys.executable, "-m", "openmmvesicle", "plot", run_csv, str(tmp_path / "run.png")], check=True,
                   env=env, capture_output=True)
    assert (tmp_path / "run.png").exists()


def test_command_line_shear_of_an_rbc_with_a_viscosity_contrast_and_a_checkpoint(tmp_path, small_vesicle):
    # python3 -m openmmvesicle shear --rbc --viscosity-ratio 5 --checkpoint F: the run writes its CSV, PNG and
    # checkpoint; run again with the same checkpoint it resumes at its end (no step left) and says so the same.
    import json
    import subprocess
    import sys
    env = command_environment()
    command = [sys.executable, "-m", "openmmvesicle", "shear", "--shear", "1.0", "--rbc", "--viscosity-ratio", "5",
               "--taus", "0.05", "--vesicle", small_vesicle, "--output", str(tmp_path / "rbc"), "--checkpoint",
               str(tmp_path / "rbc.chk"), "--threads", "1"]
    first = subprocess.run(command, capture_output=True, text=True, check=True, env=env, cwd=str(tmp_path)).stdout
    assert (tmp_path / "rbc.csv").exists() and (tmp_path / "rbc.png").exists() and (tmp_path / "rbc.chk").exists()
    rows = (tmp_path / "rbc.csv").read_text().count("\n")
    again = subprocess.run(command, capture_output=True, text=True, check=True, env=env, cwd=str(tmp_path)).stdout
    assert (tmp_path / "rbc.csv").read_text().count("\n") == rows  # nothing appended: it had finished
    summary = lambda out: json.loads(out[out.index("{"):out.rindex("}") + 1])
    assert summary(first) == summary(again)


def test_a_run_stopped_and_resumed_from_its_checkpoint_ends_exactly_as_an_uninterrupted_one(tmp_path, small_vesicle):
    def make(name, checkpoint=None):
        return runs.shear(0.5, taus=0.2, vesicle=small_vesicle, box=(16, 16, 16), output=str(tmp_path / name),
                          threads=1, checkpoint=checkpoint)

    whole = make("whole")
    whole.step(whole.steps)
    chk = str(tmp_path / "part.chk")
    first = make("part", chk)
    first.reporters.append(__import__("openmm.app", fromlist=["app"]).CheckpointReporter(chk, 100))
    first.step(350)  # stopped between checkpoints: the last one is at step 300
    del first
    second = make("part", chk)
    # advance() reports the steps it ran: from the checkpoint at step 300 on, and none for a finished run.
    assert second.advance() == whole.steps - 300
    assert second.currentStep == whole.steps
    assert make("part", chk).advance() == 0
    assert_identical(state_of(whole.context, whole.integrator), state_of(second.context, second.integrator),
                     "resumed from the checkpoint")
    # The CSV goes on after the resume (rows past the last checkpoint are written again by the resumed run).
    steps = [int(l.split(",")[0]) for l in open(tmp_path / "part.csv").read().splitlines()[1:]]
    every = steps[0]
    assert steps[-1] == whole.steps // every * every and steps == sorted(steps)


def test_command_line_sweep_on_a_local_dask_cluster(tmp_path, small_vesicle):
    import subprocess
    import sys
    env = command_environment()
    directory = str(tmp_path / "sweep")
    subprocess.run([sys.executable, "-m", "openmmvesicle", "sweep", "--shear", "0.5", "1.0", "--taus", "0.2",
                    "--vesicle", small_vesicle, "--directory", directory, "--threads", "1", "--workers", "2",
                    "--scheduler", "local"], capture_output=True, text=True, check=True, env=env, cwd=str(tmp_path))
    from openmmvesicle import sweep
    assert sorted(float(r["shear"]) for r in sweep.load_results(directory)) == [0.5, 1.0]


@pytest.mark.parametrize("axis, shortest", [("vorticity", 1), ("gradient", 2)])
def test_shear_run_places_the_discocytes_symmetry_axis(tmp_path, axis, shortest):
    # The prepared V* = 0.59 discocyte starts with its long axis along the flow (x) and its shortest axis, the disc's
    # axis of symmetry, along the vorticity (y) or the gradient (z).
    from openmmvesicle import analysis
    disc = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "paper", "data", "vesicle_discocyte.npz")
    run = runs.shear(0.5, taus=0.01, vesicle=disc, box=(36, 20, 24), output=str(tmp_path / axis), threads=1,
                     symmetry_axis=axis)
    x = run.context.getState(getPositions=True).getPositions(asNumpy=True)._value
    _, axes = analysis.principal_axes(x)
    assert abs(axes[0][0]) > 0.999 and abs(axes[2][shortest]) > 0.999
    with pytest.raises(ValueError, match="symmetry_axis"):
        runs.shear(0.5, taus=0.01, vesicle=disc, output=str(tmp_path / "bad"), symmetry_axis="flow")
