"""Reporters for ``openmm.app.Simulation`` (OpenMM's reporter protocol: ``describeNextReport`` / ``report``).

- :class:`VesicleReporter`: one CSV row per report and membrane: shape (asphericity, inclination), tank-treading
  (membrane rotation rate), reduced volume, area and volume errors against the force's targets, optionally the
  number of solvent particles inside the membrane; optionally a progress line with speed and remaining time.
- :class:`MeshReporter`: the membranes as VTK XML PolyData files ``prefix_NNNNN.vtp`` (positions, the triangles as
  bond flips left them, vertex velocities, mean curvature) and a ParaView collection ``prefix.pvd`` with their
  times. The files are written in the plain VTK XML format (no dependency: the format is a few lines of XML, and
  Debian's python3-vtk9 would add a large package for it); ParaView and VTK read them.
"""
import math
import os
import sys
import time

import numpy as np
import openmm

from . import analysis, mesh

__all__ = ["VesicleReporter", "MeshReporter", "read_rows", "membrane_triangles", "mean_curvature", "cell_field",
           "write_vtp", "write_cell_field"]


def read_rows(path):
    """The rows of a reporter's CSV (a :class:`VesicleReporter`'s, or any with a ``step`` column) as dicts of
    strings, without the rows that a resumed run wrote again: a run resumed from a checkpoint appends from the
    checkpoint's step on, so rows written after that checkpoint by the run that was stopped come twice. Where the
    step of a membrane's rows goes back, that membrane's earlier rows at that step or later are dropped (the
    resumed run's rows are kept)."""
    import csv
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or "step" not in rows[0]:
        return rows
    out, last = [], {}
    for r in rows:
        step, key = int(r["step"]), r.get("membrane")
        if key in last and step <= last[key]:
            out = [q for q in out if q.get("membrane") != key or int(q["step"]) < step]
        last[key] = step
        out.append(r)
    return out


def membrane_triangles(force, context):
    """The current triangles of each membrane of a MembraneForce in a Context (bond flips change them), as a list of
    (M_k, 3) int arrays of System particle indices, one per membrane in order."""
    triangles = np.array(force.getTrianglesInContext(context), dtype=int).reshape(-1, 3)
    membranes = np.array([force.getTriangleParameters(i)[3] for i in range(force.getNumTriangles())], dtype=int)
    return [triangles[membranes == m] for m in range(force.getNumMembranes())]


def mean_curvature(positions, triangles):
    """The discrete mean curvature H (1/nm) at each vertex of a closed triangulated surface: |L_i| / (2 sigma_i) with
    the Gompper-Kroll (cotangent) Laplacian L_i = sum_j (sigma_ij / l_ij) r_ij and the dual area sigma_i of
    docs/model.md section 1, signed positive where the surface bulges outward (a sphere of radius R: 1/R).

    positions: (N, 3) nm; triangles: (M, 3) indices into positions, counterclockwise seen from outside.
    Returns an (N,) array (0 for vertices not in any triangle)."""
    x = np.asarray(positions, dtype=float)
    t = np.asarray(triangles, dtype=int)
    L = np.zeros_like(x)
    sigma = np.zeros(len(x))
    normals = np.zeros_like(x)
    for k in range(3):
        a, b, c = t[:, k], t[:, (k + 1) % 3], t[:, (k + 2) % 3]
        u, w = x[b] - x[a], x[c] - x[a]
        cross = np.cross(u, w)
        cot = np.einsum("ij,ij->i", u, w) / np.linalg.norm(cross, axis=1)  # cot of the angle at corner a
        # The angle at a is opposite the bond b-c: it weighs that bond's contribution to L_b and L_c.
        d = x[b] - x[c]
        np.add.at(L, b, 0.5 * cot[:, None] * d)
        np.add.at(L, c, -0.5 * cot[:, None] * d)
        np.add.at(sigma, b, 0.125 * cot * np.einsum("ij,ij->i", d, d))
        np.add.at(sigma, c, 0.125 * cot * np.einsum("ij,ij->i", d, d))
        np.add.at(normals, a, cross)
    H = np.zeros(len(x))
    used = sigma > 0
    H[used] = np.linalg.norm(L[used], axis=1) / (2 * sigma[used])
    # Where the surface is convex the vertex lies outside its neighbours' plane: L points outward, with the normal.
    sign = np.sign(np.einsum("ij,ij->i", L, normals))
    H[used] *= np.where(sign[used] == 0, 1.0, sign[used])
    return H


def _unit(quantity, unit):
    return quantity.value_in_unit(unit) if openmm.unit.is_quantity(quantity) else quantity


class VesicleReporter(object):
    """Write the state of every membrane of a MembraneForce to a CSV file every ``reportInterval`` steps.

    Columns: ``step, time_ps, t_over_tau, membrane, asphericity, inclination, rotation_rate, reduced_volume,
    area_error, volume_error`` and, with ``inside=True``, ``inside`` (solvent particles inside the membrane; the
    integrator must be an MPCDIntegrator). Inclination is the angle of the longest axis to the flow (x) in the
    flow-gradient (x-z) plane; rotation_rate the membrane's angular velocity about the vorticity (y) axis (1/ps);
    the errors are relative to the force's area and volume targets (0 where none is set).

    Parameters
    ----------
    file : a path or an open text file
    reportInterval : int, steps between reports
    force : the openmmvesicle.MembraneForce in the Simulation's System
    tau : float or None, the time unit for ``t_over_tau`` (ps; e.g. eta0 R0^3 / kappa); None leaves it empty
    inside : bool, count the solvent inside each membrane (costs a pass over the solvent and the triangles)
    insideEvery : int, count it on every insideEvery-th report only (the column is empty on the others)
    progress : bool, also print speed (ns/day and steps/s) and the remaining time to standard output
    totalSteps : int or None, for the remaining time (with progress)
    append : bool, add to an existing file (a run resumed from a checkpoint) instead of starting it anew
    """

    def __init__(self, file, reportInterval, force, tau=None, inside=False, progress=False, totalSteps=None,
                 insideEvery=1, append=False):
        self._own = isinstance(file, str)
        resume = append and self._own and os.path.exists(file) and os.path.getsize(file) > 0
        self._out = open(file, "a" if resume else "w") if self._own else file
        self._interval = int(reportInterval)
        if self._interval < 1:
            raise ValueError("VesicleReporter: reportInterval must be >= 1 step, got %r" % (reportInterval,))
        self._force = force
        self._tau = None if tau is None else float(_unit(tau, openmm.unit.picosecond))
        self._inside = bool(inside)
        self._insideEvery = max(1, int(insideEvery))
        self._reports = 0
        self._progress = bool(progress)
        self._total = totalSteps
        self._header = False
        self._skipHeader = resume
        self._clock = None
        self._targets = None

    def describeNextReport(self, simulation):
        steps = self._interval - simulation.currentStep % self._interval
        return (steps, True, True, False, False)

    def _setup(self, simulation):
        f = self._force
        self._targets = []
        for m in range(f.getNumMembranes()):
            ka, a0 = f.getAreaConstraint(m)
            kv, v0 = f.getVolumeConstraint(m)
            self._targets.append((a0 if a0 > 0 else None, v0 if v0 > 0 else None))
        columns = ["step", "time_ps", "t_over_tau", "membrane", "asphericity", "inclination", "rotation_rate",
                   "reduced_volume", "area_error", "volume_error"] + (["inside"] if self._inside else [])
        if not self._skipHeader:
            self._out.write(",".join(columns) + "\n")
        self._header = True
        self._clock = (time.time(), simulation.currentStep)

    def report(self, simulation, state):
        if not self._header:
            self._setup(simulation)
        context = simulation.context
        x = state.getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        v = state.getVelocities(asNumpy=True).value_in_unit(openmm.unit.nanometer / openmm.unit.picosecond)
        t_ps = state.getTime().value_in_unit(openmm.unit.picosecond)
        box = np.diag(state.getPeriodicBoxVectors(asNumpy=True).value_in_unit(openmm.unit.nanometer))
        solvent = None
        count = self._inside and self._reports % self._insideEvery == 0
        self._reports += 1
        if count:
            solvent = context.getIntegrator().getSolventPositions()
        for m, tri in enumerate(membrane_triangles(self._force, context)):
            ids = np.unique(tri)
            p, u = x[ids], v[ids]
            local = np.searchsorted(ids, tri)
            area, volume = mesh.area(p, local), mesh.volume(p, local)
            a0, v0 = self._targets[m]
            row = [simulation.currentStep, "%.6g" % t_ps, "" if self._tau is None else "%.6g" % (t_ps / self._tau), m,
                   "%.6f" % analysis.asphericity(p), "%.6f" % analysis.inclination_angle(p),
                   "%.6g" % analysis.rotation_rate(p, u), "%.6f" % analysis.reduced_volume(area, volume),
                   "" if a0 is None else "%.6g" % (area / a0 - 1), "" if v0 is None else "%.6g" % (volume / v0 - 1)]
            if self._inside:
                row.append(int(analysis.inside(solvent, p, local, box).sum()) if count else "")
            self._out.write(",".join(str(c) for c in row) + "\n")
        self._out.flush()
        if self._progress:
            now, step = time.time(), simulation.currentStep
            start, first = self._clock
            rate = (step - first) / (now - start) if now > start and step > first else float("nan")
            dt = simulation.integrator.getStepSize().value_in_unit(openmm.unit.picosecond) \
                if openmm.unit.is_quantity(simulation.integrator.getStepSize()) else simulation.integrator.getStepSize()
            line = "step %d, t = %.4g ps: %.3g steps/s, %.3g ns/day" % (step, t_ps, rate, rate * dt * 86400e-3)
            if self._total and rate > 0:
                line += ", %.0f s left" % max(0.0, (self._total - step) / rate)
            print(line, file=sys.stdout, flush=True)

    def __del__(self):
        if getattr(self, "_own", False):
            self._out.close()


class MeshReporter(object):
    """Write the membranes of a MembraneForce as VTK XML PolyData every ``reportInterval`` steps.

    Each report writes ``prefix_NNNNN.vtp`` (NNNNN counts the reports: all membranes in one file, point data
    ``velocity`` (nm/ps), ``mean_curvature`` (1/nm) and ``membrane``; the triangles as bond flips left them) and
    rewrites ``prefix.pvd``, the ParaView collection of all files so far with their times (ps). Open the .pvd in
    ParaView to play the run. With ``solvent=True`` (an MPCDIntegrator run) each report also writes
    ``prefix_NNNNN.vti``: the solvent's mean velocity and density in each collision cell (VTK ImageData), listed
    in ``prefix_solvent.pvd``.
    """

    def __init__(self, prefix, reportInterval, force, solvent=False, append=False):
        self._solvent = bool(solvent)
        self._prefix = str(prefix)
        self._interval = int(reportInterval)
        if self._interval < 1:
            raise ValueError("MeshReporter: reportInterval must be >= 1 step, got %r" % (reportInterval,))
        self._force = force
        self._frames = []
        if append and os.path.exists(self._prefix + ".pvd"):
            # A resumed run: keep the frames written so far.
            import xml.etree.ElementTree as ET
            self._frames = [(float(d.get("timestep")), d.get("file"))
                            for d in ET.parse(self._prefix + ".pvd").getroot().iter("DataSet")]
        directory = os.path.dirname(self._prefix)
        if directory:
            os.makedirs(directory, exist_ok=True)

    def describeNextReport(self, simulation):
        steps = self._interval - simulation.currentStep % self._interval
        return (steps, True, True, False, False)

    def report(self, simulation, state):
        x = state.getPositions(asNumpy=True).value_in_unit(openmm.unit.nanometer)
        v = state.getVelocities(asNumpy=True).value_in_unit(openmm.unit.nanometer / openmm.unit.picosecond)
        t_ps = state.getTime().value_in_unit(openmm.unit.picosecond)
        parts = membrane_triangles(self._force, simulation.context)
        ids = np.unique(np.concatenate(parts))
        p, u = x[ids], v[ids]
        which = np.zeros(len(ids), dtype=int)
        H = np.zeros(len(ids))
        polys = []
        for m, tri in enumerate(parts):
            local = np.searchsorted(ids, tri)
            which[np.unique(local)] = m
            H += mean_curvature(p, local)
            polys.append(local)
        polys = np.concatenate(polys)
        name = "%s_%05d.vtp" % (self._prefix, len(self._frames))
        write_vtp(name, p, polys, {"velocity": u, "mean_curvature": H, "membrane": which})
        self._frames.append((t_ps, os.path.basename(name)))
        _write_pvd(self._prefix + ".pvd", self._frames)
        if self._solvent:
            integrator = simulation.context.getIntegrator()
            box = np.diag(state.getPeriodicBoxVectors(asNumpy=True).value_in_unit(openmm.unit.nanometer))
            cell = integrator.getCellSize()
            cell = cell.value_in_unit(openmm.unit.nanometer) if openmm.unit.is_quantity(cell) else cell
            vti = "%s_%05d.vti" % (self._prefix, len(self._frames) - 1)
            write_cell_field(vti, integrator.getSolventPositions(), integrator.getSolventVelocities(), box, cell)
            solvent_frames = [(t, f[:-4] + ".vti") for t, f in self._frames]
            _write_pvd(self._prefix + "_solvent.pvd", solvent_frames)


def _write_pvd(path, frames):
    with open(path, "w") as out:
        out.write('<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">\n'
                  '  <Collection>\n')
        for t, f in frames:
            out.write('    <DataSet timestep="%.9g" group="" part="0" file="%s"/>\n' % (t, f))
        out.write("  </Collection>\n</VTKFile>\n")


def cell_field(positions, velocities, box, cell_size):
    """The mean velocity (nm/ps) and the number of particles in each cell of a grid of ``cell_size`` over the
    periodic box: arrays of shape (nx, ny, nz, 3) and (nx, ny, nz) (empty cells: velocity 0)."""
    box = np.asarray(box, dtype=float)
    n = np.maximum(1, np.round(box / cell_size).astype(int))
    idx = np.floor(np.mod(np.asarray(positions, dtype=float), box) / (box / n)).astype(int)
    idx = np.minimum(idx, n - 1)
    flat = (idx[:, 0] * n[1] + idx[:, 1]) * n[2] + idx[:, 2]
    count = np.bincount(flat, minlength=n.prod()).astype(float)
    mean = np.zeros((n.prod(), 3))
    for d in range(3):
        mean[:, d] = np.bincount(flat, weights=np.asarray(velocities)[:, d], minlength=n.prod())
    mean[count > 0] /= count[count > 0, None]
    return mean.reshape(n[0], n[1], n[2], 3), count.reshape(tuple(n))


def write_cell_field(path, positions, velocities, box, cell_size):
    """Write :func:`cell_field` as VTK XML ImageData (cell data ``velocity`` and ``count``)."""
    mean, count = cell_field(positions, velocities, box, cell_size)
    nx, ny, nz = count.shape
    spacing = np.asarray(box, dtype=float) / np.array([nx, ny, nz])
    # VTK orders cells x fastest.
    v = np.transpose(mean, (2, 1, 0, 3)).reshape(-1, 3)
    c = np.transpose(count, (2, 1, 0)).ravel()
    with open(path, "w") as out:
        out.write('<?xml version="1.0"?>\n<VTKFile type="ImageData" version="0.1" byte_order="LittleEndian">\n'
                  '  <ImageData WholeExtent="0 %d 0 %d 0 %d" Origin="0 0 0" Spacing="%.9g %.9g %.9g">\n'
                  '    <Piece Extent="0 %d 0 %d 0 %d">\n      <CellData>\n' % (nx, ny, nz, spacing[0], spacing[1],
                                                                            spacing[2], nx, ny, nz))
        out.write('        <DataArray type="Float64" Name="velocity" NumberOfComponents="3" format="ascii">%s'
                  '</DataArray>\n' % " ".join("%.6g" % x for x in v.ravel()))
        out.write('        <DataArray type="Float64" Name="count" format="ascii">%s</DataArray>\n'
                  % " ".join("%d" % x for x in c))
        out.write("      </CellData>\n    </Piece>\n  </ImageData>\n</VTKFile>\n")


def write_vtp(path, points, triangles, point_data=None):
    """Write a triangulated surface as a VTK XML PolyData file (ASCII): points (N, 3), triangles (M, 3) indices into
    points, and optional point data {name: (N,) or (N, 3) array}."""
    points = np.asarray(points, dtype=float)
    triangles = np.asarray(triangles, dtype=int)
    if points.ndim != 2 or points.shape[1] != 3 or not np.all(np.isfinite(points)):
        raise ValueError("write_vtp: points must be a finite (N, 3) array")
    if triangles.ndim != 2 or triangles.shape[1] != 3 or (triangles.size and (triangles.min() < 0 or
                                                                           triangles.max() >= len(points))):
        raise ValueError("write_vtp: triangles must be an (M, 3) array of indices into the %d points" % len(points))

    def numbers(a, fmt="%.9g"):
        return " ".join(fmt % value for value in np.ravel(a))

    with open(path, "w") as out:
        out.write('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n'
                  '  <PolyData>\n    <Piece NumberOfPoints="%d" NumberOfPolys="%d">\n' % (len(points), len(triangles)))
        if point_data:
            out.write("      <PointData>\n")
            for name, values in point_data.items():
                values = np.asarray(values)
                components = 1 if values.ndim == 1 else values.shape[1]
                kind = "Int32" if values.dtype.kind in "iu" else "Float64"
                out.write('        <DataArray type="%s" Name="%s" NumberOfComponents="%d" format="ascii">%s</DataArray>\n'
                          % (kind, name, components, numbers(values, "%d" if kind == "Int32" else "%.9g")))
            out.write("      </PointData>\n")
        out.write('      <Points>\n        <DataArray type="Float64" NumberOfComponents="3" format="ascii">%s'
                  '</DataArray>\n      </Points>\n' % numbers(points))
        out.write('      <Polys>\n        <DataArray type="Int32" Name="connectivity" format="ascii">%s</DataArray>\n'
                  '        <DataArray type="Int32" Name="offsets" format="ascii">%s</DataArray>\n      </Polys>\n'
                  % (numbers(triangles, "%d"), numbers(3 * np.arange(1, len(triangles) + 1), "%d")))
        out.write("    </Piece>\n  </PolyData>\n</VTKFile>\n")
