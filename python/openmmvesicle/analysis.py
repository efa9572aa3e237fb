"""Shape measures of a membrane (physics.md section 6), from vertex positions or area and volume."""
import math

import numpy as np

from .mesh import positions_nm

__all__ = ["reduced_volume", "equivalent_radius", "gyration_tensor", "asphericity", "principal_axes",
           "inclination_angle", "classify_motion", "inside", "rotation_rate", "toroidal_fields",
           "toroidal_amplitudes"]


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


def _positions(positions, name):
    return positions_nm(positions, name, minimum=2)


def principal_axes(positions):
    """Eigenvalues and eigenvectors of the gyration tensor, largest first.

    Returns (eigenvalues, axes): a (3,) array l1 >= l2 >= l3 (nm^2; sqrt(l) is the rms extent along the axis)
    and a (3, 3) array whose row i is the unit vector of the axis of eigenvalue i (the sign of each axis is
    arbitrary).
    """
    x = _positions(positions, "principal_axes")
    values, vectors = np.linalg.eigh(gyration_tensor(x))
    order = np.argsort(values)[::-1]
    return values[order], vectors[:, order].T


def inclination_angle(positions, flow_axis=0, gradient_axis=2):
    """Inclination angle theta (radians, in (-pi/2, pi/2]) of a membrane in shear flow (physics.md section 6).

    theta is the angle from the flow direction to the longest principal axis of the gyration tensor of the
    positions projected onto the flow-gradient plane (its 2x2 flow-gradient block), counted positive towards
    the gradient direction: a body elongated along flow + gradient (the extensional axis of v_x = shear * z)
    has theta = +pi/4. The axis is a direction without sign, hence the range of width pi. For a shape that is
    isotropic in that plane (a sphere) the angle is undefined and NaN is returned.

    positions: (N, 3) array (nm); flow_axis, gradient_axis: distinct indices 0, 1, 2 (defaults x and z, the
    convention of MPCDIntegrator.setShearRate).
    """
    x = _positions(positions, "inclination_angle")
    if flow_axis not in (0, 1, 2) or gradient_axis not in (0, 1, 2) or flow_axis == gradient_axis:
        raise ValueError("inclination_angle: flow_axis and gradient_axis must be distinct axes 0, 1, 2, got %r, %r"
                         % (flow_axis, gradient_axis))
    g = gyration_tensor(x)
    gff, ggg, gfg = g[flow_axis, flow_axis], g[gradient_axis, gradient_axis], g[flow_axis, gradient_axis]
    # The 2x2 symmetric block's major axis is at angle (1/2) atan2(2 g_fg, g_ff - g_gg).
    if math.hypot(gff - ggg, 2 * gfg) <= 1e-12 * (gff + ggg):
        return float("nan")
    theta = 0.5 * math.atan2(2 * gfg, gff - ggg)   # in [-pi/2, pi/2]
    if theta <= -math.pi / 2:
        theta += math.pi
    return theta


def classify_motion(times, angles, drift_tolerance=0.2):
    """Classify a time series of inclination angles (radians, e.g. from inclination_angle) in shear flow.

    The angles are unwrapped modulo pi (an axis at theta and theta + pi is the same), which needs samples
    close enough that theta moves by less than pi/2 between them. Then:

    - 'tumbling': the unwrapped angle drifts by at least pi in total (one half turn: the long axis passes
      through the gradient direction theta = +-pi/2), monotonically: it never goes back by pi/4 or more
      against the direction of the drift (noise and the slowing down near theta = 0 are allowed);
    - 'tank-treading': the unwrapped angle stays inside (-pi/2, pi/2) with a range (max - min) below pi/2,
      and its mean is steady: the drift of a least-squares line through theta(t) over the whole duration,
      |slope| * (t_end - t_start), is below ``drift_tolerance`` (radians). Swinging (an oscillation of theta
      about a steady mean) is counted as tank-treading;
    - 'undetermined' otherwise (a transient, intermittent motion, or a series too short to see a half turn).

    times: (T,) strictly increasing (ps); angles: (T,) finite (radians); T >= 3.
    """
    t = np.asarray(times, dtype=float)
    a = np.asarray(angles, dtype=float)
    if t.ndim != 1 or a.shape != t.shape:
        raise ValueError("classify_motion: times and angles must be 1-D arrays of the same length, got %s and %s"
                         % (t.shape, a.shape))
    if len(t) < 3:
        raise ValueError("classify_motion: need at least 3 samples, got %d" % len(t))
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))):
        raise ValueError("classify_motion: times and angles must be finite (no NaN)")
    if np.any(np.diff(t) <= 0):
        raise ValueError("classify_motion: times must be strictly increasing")
    if not drift_tolerance > 0:
        raise ValueError("classify_motion: drift_tolerance must be > 0 radians, got %r" % drift_tolerance)
    u = np.unwrap(2 * a) / 2        # unwrap with period pi
    u += a[0] - u[0]
    net = u[-1] - u[0]
    if abs(net) >= math.pi:
        s = math.copysign(1.0, net)
        running = np.maximum.accumulate(s * u)    # the furthest point reached so far along the drift
        if np.max(running - s * u) < math.pi / 4:
            return "tumbling"
        return "undetermined"
    slope = np.polyfit(t, u, 1)[0]
    if (np.max(np.abs(u)) < math.pi / 2 and np.ptp(u) < math.pi / 2
            and abs(slope) * (t[-1] - t[0]) < drift_tolerance):
        return "tank-treading"
    return "undetermined"


def rotation_rate(positions, velocities, masses=None, vorticity_axis=1):
    """Angular velocity (rad/ps) of the membrane's vertices about the vorticity axis through their centre of
    mass: the least-squares rigid rotation, L / I = sum m (r x v)_axis / sum m |r_perp|^2 with r and v relative
    to the centre of mass and r_perp the part of r across the axis.

    A tank-treading vesicle keeps theta steady while its membrane rotates: this is then the tank-treading
    angular frequency (physics.md section 6), in the sense of the flow's own rotation: for shear
    v_x = rate * z (vorticity +rate about y) a rigid body would turn at +rate/2. Average it over many samples:
    single samples carry the thermal motion.

    positions, velocities: (N, 3) (nm, nm/ps); masses: None (equal) or (N,) amu; vorticity_axis: 0, 1 or 2
    (default y, the convention of MPCDIntegrator.setShearRate).
    """
    x = _positions(positions, "rotation_rate")
    v = _positions(velocities, "rotation_rate")
    if v.shape != x.shape:
        raise ValueError("rotation_rate: positions and velocities must have the same shape, got %s and %s"
                         % (x.shape, v.shape))
    if vorticity_axis not in (0, 1, 2):
        raise ValueError("rotation_rate: vorticity_axis must be 0, 1 or 2, got %r" % (vorticity_axis,))
    m = np.ones(len(x)) if masses is None else np.asarray(masses, dtype=float).reshape(-1)
    if m.shape != (len(x),) or not np.all(m > 0):
        raise ValueError("rotation_rate: masses must be %d positive numbers" % len(x))
    r = x - (m[:, None] * x).sum(axis=0) / m.sum()
    u = v - (m[:, None] * v).sum(axis=0) / m.sum()
    a, b = [(vorticity_axis + 1) % 3, (vorticity_axis + 2) % 3]
    momentum = np.sum(m * (r[:, a] * u[:, b] - r[:, b] * u[:, a]))
    inertia = np.sum(m * (r[:, a] ** 2 + r[:, b] ** 2))
    return float(momentum / inertia)


def inside(points, vertices, triangles, box=None, chunk=2000):
    """Which points lie inside a closed, outward-oriented triangulated surface (physics.md section 6: the
    number of solvent particles inside a vesicle is ``inside(...).sum()``).

    Winding number: the solid angles of the triangles seen from each point (Van Oosterom-Strackee) sum to
    4 pi inside and 0 outside; a point counts as inside when the sum exceeds 2 pi.

    points: (P, 3) positions (nm), e.g. ``MPCDIntegrator.getSolventPositions()``; vertices: (N, 3);
    triangles: (M, 3) vertex indices, e.g. ``MembraneForce.getTrianglesInContext(context)``.
    box: optional (3,) periodic box lengths: each point is then taken at its image nearest the surface's centre
    (the solvent is wrapped into the box, the membrane's vertices are not); the surface must span less than
    the box along every axis (ValueError otherwise).
    Returns a (P,) boolean array.
    """
    p = np.asarray(points, dtype=float).reshape(-1, 3)
    x = np.asarray(vertices, dtype=float).reshape(-1, 3)
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if len(t) == 0:
        raise ValueError("inside: no triangles")
    if t.min() < 0 or t.max() >= len(x):
        raise ValueError("inside: a triangle index is out of range (%d vertices)" % len(x))
    if not np.isfinite(p).all() or not np.isfinite(x).all():
        raise ValueError("inside: positions must be finite")
    if box is not None:
        box = np.asarray(box, dtype=float).reshape(3)
        extent = np.ptp(x, axis=0)
        if np.any(extent >= box):
            raise ValueError("inside: the surface spans %s nm, not less than the box %s nm along every axis: "
                             "its periodic images overlap" % (extent.round(3).tolist(), box.tolist()))
        centre = 0.5 * (x.min(axis=0) + x.max(axis=0))
        p = p - box * np.round((p - centre) / box)
    result = np.zeros(len(p), dtype=bool)
    # Only points in the surface's bounding box can be inside it.
    candidates = np.nonzero(np.all((p >= x.min(axis=0)) & (p <= x.max(axis=0)), axis=1))[0]
    for start in range(0, len(candidates), chunk):
        which = candidates[start:start + chunk]
        q = p[which]
        a, b, c = (x[t[:, k]][None] - q[:, None] for k in range(3))
        la, lb, lc = (np.linalg.norm(r, axis=2) for r in (a, b, c))
        numerator = np.einsum("ijk,ijk->ij", a, np.cross(b, c))
        denominator = la * lb * lc + np.einsum("ijk,ijk->ij", a, b) * lc + \
            np.einsum("ijk,ijk->ij", a, c) * lb + np.einsum("ijk,ijk->ij", b, c) * la
        result[which] = 2 * np.arctan2(numerator, denominator).sum(axis=1) > 2 * math.pi
    return result


# Toroidal (divergence-free tangential) modes of a nearly spherical membrane: the membrane-viscosity calibration
# (scripts/calibrate_membrane_viscosity*.py) measures and drives them.

def _harmonic_gradients(r, l, radius, harmonics=None):
    """Gradients (K, N, 3) of the real solid harmonics of degree l (polynomials divided by radius^l).

    l = 1: x, y, z; l = 2: xy, yz, xz, x^2 - y^2, 3z^2 - r^2. Positions r (N, 3) relative to the centre.
    harmonics: None (all) or the indices of those wanted, in that order.
    """
    x, y, z = r[:, 0], r[:, 1], r[:, 2]
    zero = np.zeros_like(x)
    one = np.ones_like(x)
    if l == 1:
        g = [(one, zero, zero), (zero, one, zero), (zero, zero, one)]
    elif l == 2:
        g = [(y, x, zero),                      # xy
             (zero, z, y),                      # yz
             (z, zero, x),                      # xz
             (2 * x, -2 * y, zero),             # x^2 - y^2
             (-2 * x, -2 * y, 4 * z)]           # 3z^2 - r^2 = 2z^2 - x^2 - y^2
    else:
        raise ValueError("toroidal modes: only l = 1 and l = 2 are implemented, got %r" % (l,))
    if harmonics is not None:
        g = [g[k] for k in harmonics]
    return np.array([np.column_stack(c) for c in g]) / radius ** l


def toroidal_fields(positions, masses, l=2, radius=1.0, harmonics=None):
    """The toroidal fields T_i = n_i x grad Y(r_i) of the real degree-l harmonics at the vertices.

    positions : (N, 3) vertex positions (nm); masses : (N,) (amu). Positions are taken relative to the
    centre of mass; n_i = r_i / |r_i| is the radial unit vector, grad Y the gradient of the polynomial
    (divided by radius^l). Returns a (K, N, 3) array, K = 2l + 1, or with ``harmonics`` (indices into
    that order, e.g. [4] for 3z^2 - r^2) only those fields.
    """
    m = np.asarray(masses, dtype=float)
    r = np.asarray(positions, dtype=float)
    r = r - (m[:, None] * r).sum(axis=0) / m.sum()
    n = r / np.linalg.norm(r, axis=1)[:, None]
    return np.cross(n[None, :, :], _harmonic_gradients(r, l, radius, harmonics))


def toroidal_amplitudes(positions, velocities, masses, l=2, radius=1.0):
    """Amplitudes a_k = sum_i m_i v_i . T_ki / sum_i m_i T_ki . T_ki of the degree-l toroidal modes.

    The mass-weighted least-squares projection of the vertex velocities (N, 3) (nm/ps) on each toroidal
    field of :func:`toroidal_fields` (one per real harmonic: l = 2 gives xy, yz, xz, x^2 - y^2, 3z^2 - r^2).
    The velocities are taken relative to the centre-of-mass velocity. For a rigid rotation v = w x r on a
    sphere |r_i| = radius, the l = 1 amplitudes are -w radius^2. Returns a (2l + 1,) array (its scale
    depends on that of the fields; the ratio C(0) / int C does not).
    """
    m = np.asarray(masses, dtype=float)
    v = np.asarray(velocities, dtype=float)
    v = v - (m[:, None] * v).sum(axis=0) / m.sum()
    T = toroidal_fields(positions, m, l, radius)
    num = np.einsum("i,kij,ij->k", m, T, v)
    den = np.einsum("i,kij,kij->k", m, T, T)
    return num / den
