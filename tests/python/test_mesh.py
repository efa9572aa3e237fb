import numpy as np
import pytest

from openmmvesicle import mesh


@pytest.mark.parametrize("n", [0, 1, 2, 3])
def test_icosphere_counts_and_unit_radius(n):
    v, t = mesh.icosphere(n)
    assert v.shape == (10 * 4 ** n + 2, 3) and v.dtype == float
    assert t.shape == (20 * 4 ** n, 3) and np.issubdtype(t.dtype, np.integer)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, rtol=1e-14)
    # Euler characteristic of a sphere: V - E + F = 2.
    assert len(v) - len(mesh.edges(t)) + len(t) == 2


@pytest.mark.parametrize("n", [0, 2, 3])
def test_icosphere_is_closed_and_outward(n):
    v, t = mesh.icosphere(n)
    assert mesh.is_closed_oriented_manifold(t)
    x = v[t]
    normals = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    assert np.all(np.einsum("ij,ij->i", normals, x.mean(axis=1)) > 0)
    # Area and volume approach the sphere's from below as the mesh is refined.
    assert 0.95 * 4 * np.pi < mesh.area(v, t) < 4 * np.pi if n >= 2 else mesh.area(v, t) < 4 * np.pi
    assert 0 < mesh.volume(v, t) < 4 * np.pi / 3


def test_reversed_triangles_are_not_consistently_oriented():
    v, t = mesh.icosphere(1)
    bad = t.copy()
    bad[0] = bad[0][::-1]
    assert not mesh.is_closed_oriented_manifold(bad)
    assert not mesh.is_closed_oriented_manifold(t[1:])


def test_mean_bond_length_of_642_vertex_icosphere():
    v, t = mesh.icosphere(3)
    # 6.64 nm radius gives bonds of about 1 nm, the tether's flat bottom.
    assert abs(mesh.mean_bond_length(v * 6.64, t) - 1.0) < 0.01


def test_negative_subdivisions_raise():
    with pytest.raises(ValueError):
        mesh.icosphere(-1)
