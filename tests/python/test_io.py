import numpy as np
import pytest

from openmmvesicle import builders, io, mesh


@pytest.fixture
def vesicle():
    x, t = builders.sphere(42)
    return x + [1.0, 2.0, 3.0], t


def test_save_load_round_trip(tmp_path, vesicle):
    x, t = vesicle
    path = tmp_path / "v.checkpoint"            # any name: nothing is appended
    io.save_vesicle(path, x, t, kappa=20.0, kT=np.float64(1.0), step=np.int64(1000), label="rbc",
                    box=np.array([16.0, 16.0, 16.0]), nested={"flips": [0.1, 10]})
    assert path.exists()
    y, u, meta = io.load_vesicle(path)
    assert np.array_equal(x, y) and y.dtype == np.float64       # bit for bit
    assert np.array_equal(t, u) and np.issubdtype(u.dtype, np.integer)
    assert meta == {"kappa": 20.0, "kT": 1.0, "step": 1000, "label": "rbc", "box": [16.0, 16.0, 16.0],
                    "nested": {"flips": [0.1, 10]}}
    assert mesh.is_closed_oriented_manifold(u)


def test_save_load_errors(tmp_path, vesicle):
    x, t = vesicle
    with pytest.raises(ValueError):
        io.save_vesicle(tmp_path / "a.npz", x[:, :2], t)
    with pytest.raises(ValueError):
        io.save_vesicle(tmp_path / "a.npz", x, t + 100)          # indices beyond the vertices
    with pytest.raises(ValueError):
        io.save_vesicle(tmp_path / "a.npz", x, t, thing=object())
    other = tmp_path / "other.npz"
    np.savez(other, positions=x, triangles=t)
    with pytest.raises(ValueError):
        io.load_vesicle(other)                                   # not written by save_vesicle


def test_write_ply(tmp_path, vesicle):
    x, t = vesicle
    path = tmp_path / "v.ply"
    io.write_ply(path, x, t)
    lines = path.read_text().splitlines()
    end = lines.index("end_header")
    header = lines[:end]
    assert header[0] == "ply" and header[1] == "format ascii 1.0"
    assert "element vertex %d" % len(x) in header and "element face %d" % len(t) in header
    assert "property list uchar int vertex_indices" in header
    body = lines[end + 1:]
    assert len(body) == len(x) + len(t)
    y = np.array([[float(v) for v in line.split()] for line in body[:len(x)]])
    assert np.array_equal(x, y)                                  # %.17g round-trips doubles exactly
    faces = np.array([[int(v) for v in line.split()] for line in body[len(x):]])
    assert np.all(faces[:, 0] == 3) and np.array_equal(faces[:, 1:], t)


def test_write_vtk(tmp_path, vesicle):
    x, t = vesicle
    rng = np.random.default_rng(1)
    curvature, velocity = rng.normal(size=len(x)), rng.normal(size=(len(x), 3))
    path = tmp_path / "v.vtk"
    io.write_vtk(path, x, t, point_data={"curvature": curvature, "velocity": velocity})
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# vtk DataFile Version")
    assert lines[2] == "ASCII" and lines[3] == "DATASET POLYDATA"
    assert lines[4] == "POINTS %d double" % len(x)
    y = np.array([[float(v) for v in line.split()] for line in lines[5:5 + len(x)]])
    assert np.array_equal(x, y)
    k = 5 + len(x)
    assert lines[k] == "POLYGONS %d %d" % (len(t), 4 * len(t))
    faces = np.array([[int(v) for v in line.split()] for line in lines[k + 1:k + 1 + len(t)]])
    assert np.all(faces[:, 0] == 3) and np.array_equal(faces[:, 1:], t)
    k += 1 + len(t)
    assert lines[k] == "POINT_DATA %d" % len(x)
    assert lines[k + 1] == "SCALARS curvature double 1" and lines[k + 2] == "LOOKUP_TABLE default"
    assert np.array_equal([float(v) for v in lines[k + 3:k + 3 + len(x)]], curvature)
    k += 3 + len(x)
    assert lines[k] == "VECTORS velocity double"
    v = np.array([[float(a) for a in line.split()] for line in lines[k + 1:k + 1 + len(x)]])
    assert np.array_equal(v, velocity) and len(lines) == k + 1 + len(x)


def test_write_vtk_without_point_data_and_errors(tmp_path, vesicle):
    x, t = vesicle
    path = tmp_path / "plain.vtk"
    io.write_vtk(path, x, t)
    text = path.read_text()
    assert "POINT_DATA" not in text and text.count("\n") == 5 + len(x) + 1 + len(t)
    with pytest.raises(ValueError):
        io.write_vtk(path, x, t, point_data={"bad name": np.zeros(len(x))})
    with pytest.raises(ValueError):
        io.write_vtk(path, x, t, point_data={"short": np.zeros(len(x) - 1)})
    with pytest.raises(ValueError):
        io.write_ply(path, x, t[:, :2])
    with pytest.raises(ValueError):
        io.write_ply(path, np.full_like(x, np.nan), t)


def test_vtk_reads_ply_and_legacy_vtk(tmp_path, vesicle):
    # Read back by another program's reader (VTK's, as ParaView uses; Debian's python3-vtk9): the same points,
    # triangles and point data. (VTK's PLY reader stores points as float32: compared to 1e-6 relative.)
    vtk = pytest.importorskip("vtk")
    from vtk.util.numpy_support import vtk_to_numpy
    x, t = vesicle
    velocity = np.random.default_rng(2).normal(size=(len(x), 3))
    io.write_ply(tmp_path / "v.ply", x, t)
    io.write_vtk(tmp_path / "v.vtk", x, t, point_data={"velocity": velocity, "index": np.arange(len(x))})
    ply = vtk.vtkPLYReader()
    ply.SetFileName(str(tmp_path / "v.ply"))
    ply.Update()
    legacy = vtk.vtkPolyDataReader()
    legacy.SetFileName(str(tmp_path / "v.vtk"))
    legacy.Update()
    for reader, rtol in ((ply, 1e-6), (legacy, 1e-12)):
        surface = reader.GetOutput()
        assert surface.GetNumberOfPoints() == len(x) and surface.GetNumberOfPolys() == len(t)
        np.testing.assert_allclose(vtk_to_numpy(surface.GetPoints().GetData()), x, rtol=rtol)
        cells = vtk_to_numpy(surface.GetPolys().GetData()).reshape(-1, 4)   # legacy layout: 3 a b c
        assert (cells[:, 0] == 3).all()
        np.testing.assert_array_equal(cells[:, 1:], t)
    data = legacy.GetOutput().GetPointData()
    np.testing.assert_allclose(vtk_to_numpy(data.GetArray("velocity")), velocity, rtol=1e-12)
    np.testing.assert_array_equal(vtk_to_numpy(data.GetArray("index")), np.arange(len(x)))
