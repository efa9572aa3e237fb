"""Shape measures of a membrane (physics.md section 6), from vertex positions or area and volume."""
import math

import numpy as np

__all__ = ["reduced_volume", "equivalent_radius", "gyration_tensor", "asphericity"]


def equivalent_radius(area):
    """R0 = sqrt(A / 4 pi): the radius of the sphere with the membrane's area."""
    return math.sqrt(area / (4 * math.pi))


def reduced_volume(area, volume):
    """V* = V / (4 pi R0^3 / 3) with R0 = sqrt(A / 4 pi): 1 for a sphere, 0.59 in the paper's runs."""
    r0 = equivalent_radius(area)
    return volume / (4 * math.pi * r0 ** 3 / 3)


def gyration_tensor(positions):
    """The 3x3 gyration tensor (1/N) sum (r - r_cm)(r - r_cm)^T of the vertices."""
    x = np.asarray(positions, dtype=float)
    d = x - x.mean(axis=0)
    return d.T @ d / len(x)


def asphericity(positions):
    """alpha = [(l1-l2)^2 + (l2-l3)^2 + (l3-l1)^2] / [2 (l1+l2+l3)^2] of the gyration tensor's eigenvalues.

    0 for a sphere, about 0.2 for a discocyte and 0.8 for a prolate at V* = 0.59, 1 for a rod.
    """
    l1, l2, l3 = np.linalg.eigvalsh(gyration_tensor(positions))
    return ((l1 - l2) ** 2 + (l2 - l3) ** 2 + (l3 - l1) ** 2) / (2 * (l1 + l2 + l3) ** 2)
