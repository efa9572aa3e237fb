"""Reporters in an openmm.app.Simulation: the CSV of VesicleReporter and the VTK files of MeshReporter, read back."""
import csv
import io
import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import openmm
import openmm.app as app
import pytest

import openmmvesicle as ov
from openmmvesicle import analysis, builders, mesh, reporters, runs


def simulation(tmp_path):
    v, t = builders.sphere(162)
    system, x, force = builders.vesicle_system(v, t, (16, 16, 16), flips=(3.0, 20))
    force.setBondFlipSeed(2)
    integrator = ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
    integrator.setSolventDensity(10)
    integrator.setThermostat(True)
    integrator.setShearRate(0.01)
    integrator.setRandomNumberSeed(2)
    sim = app.Simulation(runs.membrane_topology(len(x)), system, integrator, openmm.Platform.getPlatformByName("CPU"))
    sim.context.setPositions(x)
    sim.context.setVelocitiesToTemperature(1.0 / openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(
        openmm.unit.kilojoule_per_mole / openmm.unit.kelvin), 2)
    return sim, force, x, t


def test_mean_curvature_of_a_sphere_is_one_over_its_radius():
    v, t = mesh.icosphere(3)
    H = reporters.mean_curvature(6.0 * v, t)
    assert np.allclose(H, 1 / 6.0, rtol=1e-3)
    # Inward-oriented triangles: the outward bulge is then negative.
    assert np.allclose(reporters.mean_curvature(6.0 * v, t[:, ::-1]), -1 / 6.0, rtol=1e-3)


def test_vesicle_reporter_rows_agree_with_the_analysis(tmp_path, capsys):
    sim, force, x, t = simulation(tmp_path)
    out = io.StringIO()
    sim.reporters.append(reporters.VesicleReporter(out, 20, force, tau=80.0, inside=True, progress=True,
                                                   totalSteps=100))
    sim.step(100)
    rows = list(csv.DictReader(io.StringIO(out.getvalue())))
    assert [int(r["step"]) for r in rows] == [20, 40, 60, 80, 100]
    assert set(rows[0]) >= {"step", "time_ps", "t_over_tau", "asphericity", "inclination", "rotation_rate",
                            "reduced_volume", "area_error", "volume_error", "inside"}
    last = rows[-1]
    assert float(last["time_ps"]) == pytest.approx(0.5)
    assert float(last["t_over_tau"]) == pytest.approx(0.5 / 80.0)
    state = sim.context.getState(getPositions=True)
    p = state.getPositions(asNumpy=True)._value
    triangles = np.array(force.getTrianglesInContext(sim.context)).reshape(-1, 3)
    assert float(last["asphericity"]) == pytest.approx(analysis.asphericity(p), abs=1e-6)
    assert int(last["inside"]) == analysis.inside(sim.integrator.getSolventPositions(), p, triangles,
                                                  np.array([16.0, 16, 16])).sum()
    # Area and volume targets are the mesh's own at the start: small errors (stiff constraints, docs/model.md
    # section 1: 1 %).
    assert abs(float(last["area_error"])) < 0.01 and abs(float(last["volume_error"])) < 0.01
    assert "steps/s" in capsys.readouterr().out


def test_mesh_reporter_writes_readable_vtk_and_a_paraview_collection(tmp_path):
    sim, force, x, t = simulation(tmp_path)
    prefix = str(tmp_path / "mesh" / "vesicle")
    sim.reporters.append(reporters.MeshReporter(prefix, 50, force))
    sim.step(150)
    collection = ET.parse(prefix + ".pvd").getroot()
    files = [d.get("file") for d in collection.iter("DataSet")]
    times = [float(d.get("timestep")) for d in collection.iter("DataSet")]
    assert files == ["vesicle_00000.vtp", "vesicle_00001.vtp", "vesicle_00002.vtp"]
    assert times == pytest.approx([0.25, 0.5, 0.75])
    piece = ET.parse(os.path.join(os.path.dirname(prefix), files[-1])).getroot().find("PolyData/Piece")
    assert int(piece.get("NumberOfPoints")) == 162 and int(piece.get("NumberOfPolys")) == 320
    arrays = {a.get("Name"): np.array(a.text.split(), dtype=float) for a in piece.iter("DataArray") if a.get("Name")}
    points = np.array(piece.find("Points/DataArray").text.split(), dtype=float).reshape(-1, 3)
    state = sim.context.getState(getPositions=True, getVelocities=True)
    np.testing.assert_allclose(points, state.getPositions(asNumpy=True)._value, rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(arrays["velocity"].reshape(-1, 3), state.getVelocities(asNumpy=True)._value,
                               rtol=1e-8, atol=1e-8)
    # The triangles are the current ones (flips change them) and the offsets close each triangle.
    np.testing.assert_array_equal(arrays["connectivity"].reshape(-1, 3),
                                  np.array(force.getTrianglesInContext(sim.context)).reshape(-1, 3))
    np.testing.assert_array_equal(arrays["offsets"], 3 * np.arange(1, 321))
    assert np.all(np.isfinite(arrays["mean_curvature"])) and np.median(arrays["mean_curvature"]) > 0


def test_mesh_reporter_writes_the_solvent_cell_field(tmp_path):
    sim, force, x, t = simulation(tmp_path)
    prefix = str(tmp_path / "f")
    sim.reporters.append(reporters.MeshReporter(prefix, 40, force, solvent=True))
    sim.step(40)
    image = ET.parse(prefix + "_00000.vti").getroot().find("ImageData")
    assert image.get("WholeExtent") == "0 16 0 16 0 16"
    arrays = {a.get("Name"): np.array(a.text.split(), dtype=float) for a in image.iter("DataArray")}
    assert arrays["count"].sum() == sim.integrator.getNumSolventParticles()
    # The cell means of the velocity, weighted by the counts, give the solvent's mean velocity.
    v = arrays["velocity"].reshape(-1, 3)
    np.testing.assert_allclose((v * arrays["count"][:, None]).sum(axis=0) / arrays["count"].sum(),
                               sim.integrator.getSolventVelocities().mean(axis=0), atol=1e-5)
    assert [d.get("file") for d in ET.parse(prefix + "_solvent.pvd").getroot().iter("DataSet")] == ["f_00000.vti"]


def test_vtk_reads_the_files(tmp_path):
    # Read back by VTK itself where it is installed (Debian's python3-vtk9, not a dependency of the package).
    vtk = pytest.importorskip("vtk")
    sim, force, x, t = simulation(tmp_path)
    prefix = str(tmp_path / "m")
    sim.reporters.append(reporters.MeshReporter(prefix, 40, force, solvent=True))
    sim.step(40)
    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(prefix + "_00000.vtp")
    reader.Update()
    surface = reader.GetOutput()
    assert surface.GetNumberOfPoints() == 162 and surface.GetNumberOfPolys() == 320
    assert surface.GetPointData().GetArray("velocity").GetNumberOfComponents() == 3
    image_reader = vtk.vtkXMLImageDataReader()
    image_reader.SetFileName(prefix + "_00000.vti")
    image_reader.Update()
    image = image_reader.GetOutput()
    assert image.GetNumberOfCells() == 16 ** 3 and image.GetCellData().GetArray("count") is not None


def test_read_rows_drops_the_rows_a_resumed_run_wrote_again(tmp_path):
    from openmmvesicle import reporters
    # Two membranes reported every 10 steps; the run was stopped after step 30 and resumed from its checkpoint at
    # step 20, so steps 30 and 40 of both come again (the second time from the resumed run).
    path = tmp_path / "trace.csv"
    lines = ["step,membrane,value"]
    lines += ["%d,%d,first" % (s, m) for s in (10, 20, 30, 40) for m in (0, 1)]
    lines += ["%d,%d,resumed" % (s, m) for s in (30, 40, 50) for m in (0, 1)]
    path.write_text("\n".join(lines) + "\n")
    rows = reporters.read_rows(str(path))
    assert [(int(r["step"]), int(r["membrane"]), r["value"]) for r in rows] == (
        [(s, m, "first") for s in (10, 20) for m in (0, 1)] + [(s, m, "resumed") for s in (30, 40, 50) for m in (0, 1)])
    # A file without a step column comes back as it is.
    other = tmp_path / "other.csv"
    other.write_text("x,y\n1,2\n0,3\n")
    assert [r["x"] for r in reporters.read_rows(str(other))] == ["1", "0"]
