"""Parameter sweeps: run a task for each point of a parameter set, on a local process pool or a Dask cluster,
keeping the results in one CSV file as they come, so that an interrupted sweep resumes where it stopped.

    from openmmvesicle import sweep
    results = sweep.run(task, [{"shear": 0.5}, {"shear": 1.0}], "sweep_dir", workers=2)

``task(point)`` receives a point (a dict of parameters, plus ``"directory"``: a folder of its own under
``directory`` where it may keep checkpoint files to resume from) and returns a dict of results. Each finished point
appends one row (the point's parameters, then its results) to ``directory/results.csv``; a point whose parameters
already have a row there is not run again.
"""
import csv
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed

__all__ = ["run", "point_key", "load_results"]


def point_key(point):
    """A stable name for a point (its parameters, sorted, as JSON): the key of its row and the name of its folder."""
    if not isinstance(point, dict) or not point:
        raise ValueError("sweep: a point must be a non-empty dict of parameters, got %r" % (point,))
    return json.dumps({k: point[k] for k in sorted(point)}, sort_keys=True, separators=(",", ":"))


def _folder(point):
    name = "_".join("%s=%s" % (k, point[k]) for k in sorted(point))
    return "".join(c if c.isalnum() or c in "=._-" else "_" for c in name)


def load_results(directory):
    """The rows of ``directory/results.csv`` as a list of dicts (strings as written), [] if there is none."""
    path = os.path.join(directory, "results.csv")
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _call(task, point, directory):
    own = dict(point)
    own["directory"] = os.path.join(directory, _folder(point))
    os.makedirs(own["directory"], exist_ok=True)
    result = task(own)
    if not isinstance(result, dict):
        raise ValueError("sweep: the task must return a dict, got %r for point %s" % (type(result), point_key(point)))
    return result


def run(task, points, directory, workers=1, scheduler=None):
    """Run ``task`` for every point not finished yet; return all rows of results.csv (old and new) as dicts.

    A point whose task raises does not stop the others: their rows are kept as they come, and once every point
    has run a RuntimeError names the failed points' number and the first one's error (raised from it); running
    the sweep again retries only those.

    Parameters
    ----------
    task : a picklable function point -> dict (a module-level function)
    points : iterable of dicts of parameters (JSON-serializable values)
    directory : folder of the sweep (created): results.csv and one folder per point
    workers : local processes (a process pool; with a Dask scheduler "local", its workers)
    scheduler : None, or the address of a running Dask distributed scheduler ("tcp://host:8786"), or a
        ``distributed.Client``, or "local" (a Dask cluster of ``workers`` processes on this machine, started and
        stopped here): the points then run on that cluster (Debian's python3-distributed)
    """
    os.makedirs(directory, exist_ok=True)
    points = list(points)
    keys = [point_key(p) for p in points]
    if len(set(keys)) != len(keys):
        raise ValueError("sweep: the same point is given twice")
    if int(workers) < 1:
        raise ValueError("sweep: workers must be >= 1, got %r" % (workers,))
    done = {row["point"] for row in load_results(directory)}
    todo = [p for p, k in zip(points, keys) if k not in done]
    path = os.path.join(directory, "results.csv")

    def record(point, result):
        row = {"point": point_key(point)}
        row.update({k: point[k] for k in sorted(point)})
        row.update(result)
        exists = os.path.exists(path)
        fields = list(row)
        if exists:
            with open(path, newline="") as f:
                header = next(csv.reader(f), None)
            if header:
                fields = header + [k for k in row if k not in header]
                if fields != header:
                    # New columns: rewrite the file with the wider header.
                    rows = load_results(directory)
                    with open(path, "w", newline="") as f:
                        writer = csv.DictWriter(f, fieldnames=fields)
                        writer.writeheader()
                        writer.writerows(rows)
        with open(path, "a", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=fields)
            if not exists:
                writer.writeheader()
            writer.writerow(row)

    failures = []

    def collect(point, future):
        # A point that fails does not stop the others, nor lose their rows: the failures are raised at the end.
        try:
            result = future.result()
        except Exception as error:  # the task's own error, reported with its point
            sys.stderr.write("sweep: point %s failed: %s: %s\n" % (point_key(point), type(error).__name__, error))
            failures.append((point, error))
            return
        record(point, result)

    if scheduler is not None:
        try:
            import distributed
        except ImportError:
            raise RuntimeError("sweep: a Dask scheduler was given but the distributed package is not installed "
                               "(Debian: apt-get install python3-distributed)")
        cluster = None
        if isinstance(scheduler, distributed.Client):
            client = scheduler
        elif scheduler == "local":
            cluster = distributed.LocalCluster(n_workers=int(workers), threads_per_worker=1, dashboard_address=None)
            client = distributed.Client(cluster)
        else:
            client = distributed.Client(scheduler)
        try:
            futures = {client.submit(_call, task, p, os.path.abspath(directory), pure=False): p for p in todo}
            for future in distributed.as_completed(futures):
                collect(futures[future], future)
        finally:
            if cluster is not None:
                client.close()
                cluster.close()
    else:
        with ProcessPoolExecutor(max_workers=int(workers)) as pool:
            futures = {pool.submit(_call, task, p, directory): p for p in todo}
            for future in as_completed(futures):
                collect(futures[future], future)
    if failures:
        point, error = failures[0]
        raise RuntimeError("sweep: %d of %d points failed (their rows are not in %s; the others' are); the first, %s: "
                           "%s: %s" % (len(failures), len(todo), path, point_key(point), type(error).__name__,
                                       error)) from error
    return load_results(directory)
