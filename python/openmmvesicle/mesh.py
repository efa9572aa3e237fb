"""Triangulated closed surfaces as numpy arrays: vertices (N, 3) float, triangles (M, 3) int.

Triangles are listed counterclockwise seen from outside (outward normals), the convention of
:class:`openmmvesicle.MembraneForce`.
"""
import numpy as np

__all__ = ["icosphere", "edges", "area", "volume", "mean_bond_length", "is_closed_oriented_manifold", "positions_nm"]


def positions_nm(positions, name, what="positions", minimum=1):
    """Positions as a finite (N, 3) float array in nm, N >= minimum: accepts numpy arrays, lists and
    openmm.unit quantities (converted to nm). ValueError naming ``name`` and ``what`` otherwise."""
    try:
        import openmm.unit as u

        if u.is_quantity(positions):
            positions = positions.value_in_unit(u.nanometer)
    except ImportError:  # pragma: no cover
        pass
    x = np.asarray(positions, dtype=float)
    if x.ndim != 2 or x.shape[1] != 3 or len(x) < minimum:
        raise ValueError("%s: %s must be an (N, 3) array (nm) with N >= %d, got shape %s"
                         % (name, what, minimum, x.shape))
    if not np.all(np.isfinite(x)):
        raise ValueError("%s: %s hold NaN or infinite values" % (name, what))
    return x


def icosphere(subdivisions):
    """A unit sphere triangulated by subdividing an icosahedron ``subdivisions`` times.

    Each subdivision splits every triangle into four and projects the new vertices on the sphere:
    10·4^n + 2 vertices and 20·4^n triangles (n = 3 gives 642 vertices).

    Returns (vertices, triangles): a (N, 3) float array of unit vectors and a (M, 3) int array of
    vertex indices, counterclockwise seen from outside.
    """
    subdivisions = int(subdivisions)
    if subdivisions < 0:
        raise ValueError("icosphere: subdivisions must be >= 0, got %d" % subdivisions)
    t = (1.0 + 5.0 ** 0.5) / 2.0
    vertices = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
                (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    vertices = [np.array(v, dtype=float) / np.linalg.norm(v) for v in vertices]
    triangles = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4),
                 (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8),
                 (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    for _ in range(subdivisions):
        midpoints = {}

        def middle(a, b):
            key = (min(a, b), max(a, b))
            if key not in midpoints:
                m = vertices[a] + vertices[b]
                vertices.append(m / np.linalg.norm(m))
                midpoints[key] = len(vertices) - 1
            return midpoints[key]

        refined = []
        for i, j, k in triangles:
            a, b, c = middle(i, j), middle(j, k), middle(k, i)
            refined += [(i, a, c), (j, b, a), (k, c, b), (a, b, c)]
        triangles = refined
    return np.array(vertices), np.array(triangles, dtype=np.int64)


def edges(triangles):
    """The bonds of a triangulation: a (E, 2) int array of vertex pairs (i < j), sorted."""
    t = np.asarray(triangles)
    pairs = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    pairs.sort(axis=1)
    return np.unique(pairs, axis=0)


def area(vertices, triangles):
    """Total area of the triangles (units of the vertices squared)."""
    x = np.asarray(vertices)[np.asarray(triangles)]
    return 0.5 * np.linalg.norm(np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0]), axis=1).sum()


def volume(vertices, triangles):
    """Enclosed volume (1/6) Σ r1·(r2 × r3); positive for outward orientation."""
    x = np.asarray(vertices)[np.asarray(triangles)]
    return np.einsum("ij,ij->i", x[:, 0], np.cross(x[:, 1], x[:, 2])).sum() / 6.0


def mean_bond_length(vertices, triangles):
    """Mean length of the bonds (edges) of the triangulation."""
    e = edges(triangles)
    x = np.asarray(vertices)
    return np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1).mean()


def is_closed_oriented_manifold(triangles):
    """True if every bond is shared by exactly two triangles running along it in opposite directions.

    (The full check, including single fans at every vertex, is done by MembraneForce at Context creation.)
    """
    t = np.asarray(triangles)
    directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    forward = {tuple(d) for d in directed}
    if len(forward) != len(directed):
        return False
    return all((b, a) in forward for a, b in forward)
