"""Flow measurements on the MPCD solvent and the SRD theory they are compared with (docs/model.md sections 3, 5).

Arrays are numpy (N, 3) in nm and nm/ps, as MPCDIntegrator.getSolventPositions/Velocities return them.
"""
import math

import numpy as np

__all__ = ["toroidal_mode_friction", "srd_viscosity", "mpc_at_viscosity", "angular_momentum_viscosity",
           "collision_viscosity", "COLLISION_RULES", "viscosity_ratio", "mass_for_viscosity_ratio", "srd_self_diffusion", "poiseuille_velocity", "velocity_profile", "radial_profile",
           "temperature"]


def toroidal_mode_friction(l, radius, membrane_viscosity=0.0, solvent_viscosity=0.0):
    """The friction per area (1/ps times mass per area: amu/(nm^2 ps)) that damps a degree-l toroidal (divergence-free,
    tangential) velocity field of a fluid membrane on a sphere of ``radius`` (nm): (l(l+1) - 2) eta_mb / R^2 from
    the membrane's 2D viscosity eta_mb (amu/ps; surface Stokes equations, Henle and Levine, PRE 81, 011905
    (2010)) plus (2l + 1) eta0 / R from a solvent of viscosity eta0 (amu/(nm ps)) inside and outside, Lamb's
    tractions (l + 2) eta0 / R outside and (l - 1) eta0 / R inside. l = 2: 4 eta_mb / R^2 + 5 eta0 / R; the
    membrane-viscosity calibration (scripts/calibrate_membrane_viscosity*.py) inverts it."""
    if l < 1 or not radius > 0:
        raise ValueError("toroidal_mode_friction: l must be >= 1 and radius > 0")
    return (l * (l + 1) - 2) * membrane_viscosity / radius ** 2 + (2 * l + 1) * solvent_viscosity / radius


def srd_viscosity(density, kT, mass, collision_time, rotation_angle, cell_size=1.0, angular_momentum=False):
    """Shear viscosity of SRD with random grid shift (Kikuchi et al., JCP 119, 6388 (2003)).

    With E = n - 1 + exp(-n):
    eta_kin = (n kT h / a^3) [5n / (E (4 - 2 cos a - 2 cos 2a)) - 1/2],
    eta_coll = (m / (18 a h)) (1 - cos a) E. Returns (eta_kin, eta_coll, eta) in amu/(nm ps).
    n = 10, h = 0.1, alpha = 130 degrees (reduced units) give 0.486 + 8.214 = 8.700.

    With ``angular_momentum`` (SRD+a, MPCDIntegrator.setAngularMomentumConservation): the correction keeps each
    cell's rigid rotation through the collision, which keeps more of the kinetic stress and moves about half as
    much momentum across a plane (:func:`angular_momentum_viscosity`); n = 10, h = 0.1, 130 degrees give about
    0.53 + 3.69 = 4.22.
    """
    if angular_momentum:
        return angular_momentum_viscosity(density, kT, mass, collision_time, rotation_angle, cell_size)
    n, h, a, alpha = density, collision_time, cell_size, rotation_angle
    e = n - 1 + math.exp(-n)
    kinetic = n * kT * h / a ** 3 * (5 * n / (e * (4 - 2 * math.cos(alpha) - 2 * math.cos(2 * alpha))) - 0.5)
    collisional = mass / (18 * a * h) * (1 - math.cos(alpha)) * e
    return kinetic, collisional, kinetic + collisional


def mpc_at_viscosity(density, kT, mass, collision_time, cell_size=1.0, angular_momentum=False):
    """Shear viscosity of MPC-AT (MPCDIntegrator.AndersenThermostat; Noguchi, Kikuchi and Gompper, EPL 78, 10005
    (2007)): with E = n - 1 + exp(-n),
    eta_kin = (n kT h / a^3) [n / E - 1/2], eta_coll = m E / (12 a h) (the relative velocities are drawn anew:
    SRD's (2/3)(1 - cos alpha) memory factor becomes 1). Returns (eta_kin, eta_coll, eta) in amu/(nm ps);
    n = 10, h = 0.1 (reduced units) give 0.611 + 7.500 = 8.111. With ``angular_momentum`` (MPC-AT+a):
    :func:`angular_momentum_viscosity`; n = 10, h = 0.1 give about 0.66 + 3.37 = 4.02."""
    if angular_momentum:
        return angular_momentum_viscosity(density, kT, mass, collision_time, None, cell_size)
    n, h, a = density, collision_time, cell_size
    e = n - 1 + math.exp(-n)
    kinetic = n * kT * h / a ** 3 * (n / e - 0.5)
    collisional = mass * e / (12 * a * h)
    return kinetic, collisional, kinetic + collisional


def _poisson(n, count):
    return math.exp(count * math.log(n) - n - math.lgamma(count + 1))


def angular_momentum_viscosity(density, kT, mass, collision_time, rotation_angle=None, cell_size=1.0):
    """Shear viscosity of the angular-momentum-conserving rules: SRD+a (rotation by ``rotation_angle``, rad) or,
    with ``rotation_angle=None``, MPC-AT+a. Returns (eta_kin, eta_coll, eta) in amu/(nm ps).

    Both parts as for the plain rules (molecular chaos, Poisson numbers N of particles per cell, positions uniform
    in the shifted cells), with the "+a" correction: a collision keeps the projection P = P_cm + P_rot of a cell's
    velocities onto its translations and rigid rotations (omega = Pi^-1 L). The kinetic viscosity is
    (n kT h / a^3) [1 / (1 - r) - 1/2], r the fraction of the xy kinetic stress a collision keeps (per particle,
    averaged over N): r_N = [g1 + 2 rho1 (t - g1) + phi (2N - 2t + g1)] / 2N for SRD+a, with rho1 = (1 + 2 cos
    alpha)/3 and phi = (1 + 2 cos alpha + 2 cos 2 alpha)/5 the rotation's averages on vectors and on traceless
    tensors, and r_N = g1 / 2N for MPC-AT+a (g1 = <tr(P B P B)>, t = 4, or 10/3 at N = 2; with P = P_cm alone,
    g1 = t = 2, this is Kikuchi et al.'s SRD formula exactly). The collisional viscosity is (m / (a h)) f <c>,
    c_N the mean xy momentum moment a collision moves in linear shear (per unit m, shear rate and a^2; (N - 1)/12
    without the correction, about (N - 1.9)/24 with it) and f = (2/3)(1 - cos alpha) for SRD+a, 1 for MPC-AT+a.
    g1 and c are Monte Carlo cell averages (scripts/am_collision_table.py: relative errors below 1e-3 from N = 4
    on); beyond N = 60 they are extrapolated (g1 constant, c with its slope 1/24). Measured (docs/validation.md):
    about 1 % above at the mean free path h sqrt(kT/m) = 0.1 a, 2-3 % above at 0.125 a (molecular chaos leaves
    out the correlations the kept rotation carries between collisions).
    """
    n, h, a = density, collision_time, cell_size
    if not n > 0:
        raise ValueError("angular_momentum_viscosity: the density must be > 0")
    if rotation_angle is None:
        f, rho1, phi = 1.0, 0.0, 0.0
    else:
        f = 2.0 / 3.0 * (1 - math.cos(rotation_angle))
        rho1 = (1 + 2 * math.cos(rotation_angle)) / 3
        phi = (1 + 2 * math.cos(rotation_angle) + 2 * math.cos(2 * rotation_angle)) / 5
    kept, moment = _poisson(n, 1), 0.0  # a particle alone in its cell keeps its velocity
    last = len(_AM_CELL_AVERAGES) + 1
    # N up to where the Poisson weights are below 1e-16 past the peak (about n + 9 sqrt(n) + 20)
    count = 2
    while True:
        weight = _poisson(n, count)
        if count > n and weight < 1e-16:
            break
        if count <= last:
            g1, c = _AM_CELL_AVERAGES[count - 2]
        else:
            g1, c = _AM_CELL_AVERAGES[-1][0], _AM_CELL_AVERAGES[-1][1] + (count - last) / 24.0
        t = 10.0 / 3.0 if count == 2 else 4.0
        if rotation_angle is None:
            r = g1 / (2 * count)
        else:
            r = (g1 + 2 * rho1 * (t - g1) + phi * (2 * count - 2 * t + g1)) / (2 * count)
        kept += weight * count * r
        moment += weight * c
        count += 1
    r = kept / n
    kinetic = n * kT * h / a ** 3 * (1 / (1 - r) - 0.5)
    collisional = mass * f * moment / (a * h)
    return kinetic, collisional, kinetic + collisional


# (g1, c) for N = 2, 3, ..., 60 particles in a cell: scripts/am_collision_table.py --samples 200000 --max 60 (seed
# 2026; largest relative standard errors 4.2e-4 for g1 and 3.3e-3 for c, the latter at N = 2, below 1e-3 from N = 4).
_AM_CELL_AVERAGES = (
    (2.93617, 0.01783),  # N = 2
    (3.11797, 0.04963),  # N = 3
    (2.96744, 0.08838),  # N = 4
    (2.87379, 0.12887),  # N = 5
    (2.80753, 0.17024),  # N = 6
    (2.76450, 0.21109),  # N = 7
    (2.72891, 0.25308),  # N = 8
    (2.70394, 0.29482),  # N = 9
    (2.68256, 0.33646),  # N = 10
    (2.66537, 0.37798),  # N = 11
    (2.65054, 0.41998),  # N = 12
    (2.63925, 0.46159),  # N = 13
    (2.62835, 0.50315),  # N = 14
    (2.62022, 0.54481),  # N = 15
    (2.61218, 0.58636),  # N = 16
    (2.60492, 0.62863),  # N = 17
    (2.59885, 0.66994),  # N = 18
    (2.59439, 0.71180),  # N = 19
    (2.58910, 0.75322),  # N = 20
    (2.58455, 0.79524),  # N = 21
    (2.58037, 0.83716),  # N = 22
    (2.57642, 0.87874),  # N = 23
    (2.57319, 0.92048),  # N = 24
    (2.57141, 0.96132),  # N = 25
    (2.56790, 1.00338),  # N = 26
    (2.56483, 1.04615),  # N = 27
    (2.56258, 1.08737),  # N = 28
    (2.56045, 1.12914),  # N = 29
    (2.55847, 1.17033),  # N = 30
    (2.55667, 1.21236),  # N = 31
    (2.55473, 1.25337),  # N = 32
    (2.55316, 1.29606),  # N = 33
    (2.55119, 1.33790),  # N = 34
    (2.55017, 1.37897),  # N = 35
    (2.54905, 1.42069),  # N = 36
    (2.54773, 1.46142),  # N = 37
    (2.54623, 1.50431),  # N = 38
    (2.54480, 1.54639),  # N = 39
    (2.54379, 1.58738),  # N = 40
    (2.54230, 1.62901),  # N = 41
    (2.54194, 1.67008),  # N = 42
    (2.54081, 1.71229),  # N = 43
    (2.53985, 1.75437),  # N = 44
    (2.53864, 1.79613),  # N = 45
    (2.53839, 1.83651),  # N = 46
    (2.53708, 1.87949),  # N = 47
    (2.53629, 1.92128),  # N = 48
    (2.53579, 1.96254),  # N = 49
    (2.53505, 2.00418),  # N = 50
    (2.53403, 2.04609),  # N = 51
    (2.53383, 2.08653),  # N = 52
    (2.53317, 2.12843),  # N = 53
    (2.53195, 2.17117),  # N = 54
    (2.53177, 2.21195),  # N = 55
    (2.53152, 2.25345),  # N = 56
    (2.53050, 2.29607),  # N = 57
    (2.52976, 2.33739),  # N = 58
    (2.52925, 2.37888),  # N = 59
    (2.52892, 2.42087),  # N = 60
)


COLLISION_RULES = ("SRD", "MPC-AT")


def collision_viscosity(density, kT, mass, collision_time, rotation_angle, rule="SRD", angular_momentum=False,
                        cell_size=1.0):
    """The shear viscosity (eta_kin, eta_coll, eta) in amu/(nm ps) of the collision ``rule``, "SRD"
    (:func:`srd_viscosity`, rotation by ``rotation_angle``) or "MPC-AT" (:func:`mpc_at_viscosity`; the angle is not
    used), with the angular-momentum correction where ``angular_momentum`` (SRD+a, MPC-AT+a): the rules of
    MPCDIntegrator.setCollisionRule and setAngularMomentumConservation."""
    if rule == "SRD":
        return srd_viscosity(density, kT, mass, collision_time, rotation_angle, cell_size, angular_momentum)
    if rule == "MPC-AT":
        return mpc_at_viscosity(density, kT, mass, collision_time, cell_size, angular_momentum)
    raise ValueError("collision rule must be one of %s, got %r" % (", ".join(COLLISION_RULES), rule))


def viscosity_ratio(mass_inside, mass_outside, density, kT, collision_time, rotation_angle, cell_size=1.0,
                    angular_momentum=False, rule="SRD"):
    """lambda = eta_in / eta_out of two fluids that differ only in their particles' mass (the solvent inside
    and outside a membrane, ``MPCDIntegrator.setSolventMassInside``), for the collision ``rule`` ("SRD" or
    "MPC-AT", with ``angular_momentum`` their "+a" variants; :func:`collision_viscosity`): eta_kin does not depend
    on the mass, eta_coll grows in proportion to it."""
    inside = collision_viscosity(density, kT, mass_inside, collision_time, rotation_angle, rule, angular_momentum,
                                 cell_size)[2]
    outside = collision_viscosity(density, kT, mass_outside, collision_time, rotation_angle, rule, angular_momentum,
                                  cell_size)[2]
    return inside / outside


def mass_for_viscosity_ratio(ratio, mass_outside, density, kT, collision_time, rotation_angle, cell_size=1.0,
                             angular_momentum=False, rule="SRD"):
    """The inside particles' mass (amu) that gives the viscosity ratio lambda = eta_in / eta_out
    (:func:`viscosity_ratio`, for the same ``rule`` and ``angular_momentum``); ValueError if no positive mass does
    (lambda at most eta_kin / eta_out)."""
    kinetic, collisional, eta = collision_viscosity(density, kT, mass_outside, collision_time, rotation_angle, rule,
                                                    angular_momentum, cell_size)
    mass = (ratio * eta - kinetic) / (collisional / mass_outside)
    if not (mass > 0 and math.isfinite(mass)):
        raise ValueError("mass_for_viscosity_ratio: a viscosity ratio of %g needs a mass <= 0 (the smallest ratio "
                         "is eta_kin / eta = %.3g here)" % (ratio, kinetic / eta))
    return mass


def srd_self_diffusion(density, kT, mass, collision_time, rotation_angle):
    """Self-diffusion coefficient D = (kT h / 2m) [3n / (E (1 - cos alpha)) - 1] (nm^2/ps)."""
    n = density
    e = n - 1 + math.exp(-n)
    return kT * collision_time / (2 * mass) * (3 * n / (e * (1 - math.cos(rotation_angle))) - 1)


def poiseuille_velocity(r, radius, density, mass, acceleration, viscosity, cell_size=1.0):
    """v_z(r) = n m g (R^2 - r^2) / (4 eta) in a capillary of radius R (n per cell of size a)."""
    rho = density * mass / cell_size ** 3
    return rho * acceleration * (radius ** 2 - np.asarray(r) ** 2) / (4 * viscosity)


def velocity_profile(positions, velocities, box_length, axis=2, component=0, bins=10):
    """Mean velocity component `component` in `bins` slabs along `axis`.

    Returns (slab centres, mean velocity, counts); the centres run from 0 to box_length.
    """
    x = np.asarray(positions)[:, axis]
    v = np.asarray(velocities)[:, component]
    index = np.clip((x / box_length * bins).astype(int), 0, bins - 1)
    counts = np.bincount(index, minlength=bins)
    sums = np.bincount(index, weights=v, minlength=bins)
    centres = (np.arange(bins) + 0.5) * box_length / bins
    with np.errstate(invalid="ignore", divide="ignore"):
        return centres, sums / counts, counts


def radial_profile(positions, velocities, centre, radius, bins=8, component=2):
    """Mean velocity component in rings of equal width around an axis along z through centre (x, y), out to
    ``radius`` (nm; particles farther out are left out): the measured profile of a capillary flow, to set beside
    :func:`poiseuille_velocity`.

    Returns (ring mid-radii, mean velocity, counts).
    """
    p = np.asarray(positions)
    v = np.asarray(velocities)[:, component]
    r = np.hypot(p[:, 0] - centre[0], p[:, 1] - centre[1])
    inside = r < radius
    index = np.clip((r[inside] / radius * bins).astype(int), 0, bins - 1)
    counts = np.bincount(index, minlength=bins)
    sums = np.bincount(index, weights=v[inside], minlength=bins)
    mids = (np.arange(bins) + 0.5) * radius / bins
    with np.errstate(invalid="ignore", divide="ignore"):
        return mids, sums / counts, counts


def temperature(velocities, mass=1.0, mean_flow=None):
    """kT (kJ/mol) from the velocities relative to the mean flow (an (N, 3) array or None for the mean)."""
    v = np.asarray(velocities, dtype=float)
    u = v - (v.mean(axis=0) if mean_flow is None else np.asarray(mean_flow))
    return mass * np.einsum("ij,ij->", u, u) / (3 * (len(v) - 1))
