import math

import numpy as np
import pytest

from openmmvesicle import analysis, mesh


def test_reduced_volume_of_sphere_is_one():
    r = 5.7
    assert analysis.reduced_volume(4 * math.pi * r ** 2, 4 * math.pi * r ** 3 / 3) == pytest.approx(1.0, rel=1e-14)


def test_reduced_volume_of_icosphere_below_one():
    v, t = mesh.icosphere(3)
    vs = analysis.reduced_volume(mesh.area(v, t), mesh.volume(v, t))
    assert 0.99 < vs < 1.0  # the inscribed polyhedron is slightly less round than the sphere


def test_asphericity_limits():
    v, t = mesh.icosphere(3)
    assert analysis.asphericity(v) < 1e-10  # icosahedral symmetry: isotropic gyration tensor
    rod = np.column_stack([np.linspace(-1, 1, 101), np.zeros(101), np.zeros(101)])
    assert analysis.asphericity(rod) == pytest.approx(1.0)
    # An ellipsoid with semi-axes (a, b, b): eigenvalues proportional to (a^2, b^2, b^2).
    a, b = 2.0, 1.0
    e = v * [a, b, b]
    l1, l2 = a * a, b * b
    expected = 2 * (l1 - l2) ** 2 / (2 * (l1 + 2 * l2) ** 2)
    assert analysis.asphericity(e) == pytest.approx(expected, rel=1e-2)
