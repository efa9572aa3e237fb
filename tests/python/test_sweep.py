"""Sweeps: every point once, results kept as they come, an interrupted sweep resumes without redoing points."""
import os

import pytest

from openmmvesicle import sweep


def square(point):
    # A task that keeps a "checkpoint" in its own folder, as a simulation would.
    with open(os.path.join(point["directory"], "checkpoint"), "a") as f:
        f.write("x")
    if point.get("fail"):
        raise RuntimeError("interrupted")
    return {"square": point["a"] ** 2}


def test_a_sweep_runs_each_point_once_and_resumes(tmp_path):
    directory = str(tmp_path / "sweep")
    points = [{"a": a} for a in range(4)]
    # Interrupted: the third point fails, after the first two finished.
    with pytest.raises(RuntimeError, match="interrupted"):
        sweep.run(square, points[:2] + [{"a": 2, "fail": True}], directory)
    assert [r["a"] for r in sweep.load_results(directory)] == ["0", "1"]
    # Started again with all points: only the unfinished ones run.
    rows = sweep.run(square, points, directory)
    assert sorted(int(r["a"]) for r in rows) == [0, 1, 2, 3]
    assert {int(r["a"]): int(r["square"]) for r in rows} == {0: 0, 1: 1, 2: 4, 3: 9}
    for a in (0, 1):
        with open(os.path.join(directory, "a=%d" % a, "checkpoint")) as f:
            assert f.read() == "x"  # not run a second time


def test_a_sweep_on_local_processes(tmp_path):
    rows = sweep.run(square, [{"a": a} for a in range(4)], str(tmp_path), workers=2)
    assert {int(r["a"]): int(r["square"]) for r in rows} == {0: 0, 1: 1, 2: 4, 3: 9}


def test_bad_points_raise(tmp_path):
    with pytest.raises(ValueError, match="twice"):
        sweep.run(square, [{"a": 1}, {"a": 1}], str(tmp_path))
    with pytest.raises(ValueError, match="non-empty dict"):
        sweep.run(square, [3], str(tmp_path))


def test_a_sweep_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            rows = sweep.run(square, [{"a": a} for a in range(4)], str(tmp_path), scheduler=client)
    assert {int(r["a"]): int(r["square"]) for r in rows} == {0: 0, 1: 1, 2: 4, 3: 9}


def test_a_failed_point_does_not_lose_the_others(tmp_path):
    # The first point fails: the others still run and keep their rows; the error comes at the end, naming it.
    directory = str(tmp_path / "sweep")
    points = [{"a": 0, "fail": True}] + [{"a": a} for a in (1, 2, 3)]
    for workers in (1, 2):
        with pytest.raises(RuntimeError, match=r"1 of \d points failed.*\"a\":0.*interrupted"):
            sweep.run(square, points, directory, workers=workers)
        assert sorted(int(r["a"]) for r in sweep.load_results(directory)) == [1, 2, 3]
