"""Membrane viscosity as a function of the bond-flip rate: the measured calibration (docs/model.md section 1).

The flip rate Gamma (attempts per bond per ps) sets the membrane's 2D shear viscosity eta_mb: fewer flips, more
viscous. The papers do not tabulate it; ``data/membrane_viscosity.csv`` holds our measurements for the paper's
membrane (500 vertices, bonds about 1 nm, kappa = 20 kT, vertex mass 1 amu, kT = 1 kJ/mol, a sphere of
R = 5.83 nm), each row labelled by its ``method`` and ``medium``:

- ``forced``, ``solvent``: a steady l = 2 toroidal body force drives the membrane of a vesicle in the paper's
  MPCD solvent (n = 10, alpha = 130 deg, h = 0.1 ps); eta_mb from the driven velocity after subtracting the
  solvent's Stokes drag 5 eta0 / R (``scripts/calibrate_membrane_viscosity_forced.py --medium solvent``). It
  includes what the vertices' own SRD collisions add: the viscosity a vesicle in the paper's runs has. This is
  what :func:`flip_rate` and :func:`membrane_viscosity` use unless told otherwise;
- ``forced``, ``none``: the same without solvent, the heat taken out by a Langevin friction that is subtracted;
- ``relaxation``, ``none``: the equilibrium decay of the l = 2 toroidal modes without solvent (Green-Kubo,
  ``scripts/calibrate_membrane_viscosity.py``), an independent method on the membrane alone.

eta_mb is a property of the membrane model (and, with solvent, of its coupling); the reduced
eta*_mb = eta_mb / (eta0 R0) also depends on the solvent viscosity eta0 and the vesicle size R0, which the
functions below take as parameters. Rows with resolved = 0 (not told apart from a solid, or with a relative
error above 15 %) are kept in the table but not used. Outside the measured range the functions raise
ValueError rather than extrapolate.
"""
import math
import os

import numpy as np

__all__ = ["membrane_viscosity_table", "membrane_viscosity", "flip_rate", "bond_flips", "METHODS"]

_TABLE = os.path.join(os.path.dirname(__file__), "data", "membrane_viscosity.csv")
_TEXT_COLUMNS = ("method", "medium")
#: The (method, medium) pairs of the table; the first is the default of the functions below.
METHODS = (("forced", "solvent"), ("forced", "none"), ("relaxation", "none"))


def membrane_viscosity_table(path=None, method=None, medium=None):
    """The calibration table: (columns, notes). columns maps each CSV column name (method, medium,
    flip_rate_per_ps, eta_mb, eta_mb_error, eta_star, ...) to a numpy array (strings for method and medium),
    rows sorted by method, medium and flip rate; with ``method`` and/or ``medium`` only those rows. notes is the
    list of the file's comment lines (parameters of the measurements and the commands that made them)."""
    path = path or _TABLE
    notes, rows, header = [], [], None
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            if line.startswith("#"):
                notes.append(line.lstrip("# "))
            elif header is None:
                header = line.split(",")
            else:
                values = line.split(",")
                if len(values) != len(header):
                    raise ValueError("membrane_viscosity_table: a row of %s has %d values for %d columns"
                                     % (path, len(values), len(header)))
                rows.append(values)
    if header is None or not rows:
        raise ValueError("membrane_viscosity_table: no data in %s" % path)
    table = {}
    for k, name in enumerate(header):
        column = [r[k] for r in rows]
        table[name] = np.array(column) if name in _TEXT_COLUMNS else np.array([float(v) for v in column])
    keep = np.ones(len(rows), dtype=bool)
    if method is not None:
        keep &= table.get("method", np.array(["relaxation"] * len(rows))) == method
    if medium is not None:
        keep &= table.get("medium", np.array(["none"] * len(rows))) == medium
    order = sorted(np.nonzero(keep)[0], key=lambda i: tuple(table[c][i] for c in _TEXT_COLUMNS if c in table)
                   + (table["flip_rate_per_ps"][i],))
    return {name: column[order] for name, column in table.items()}, notes


def _check_method(method, medium, name):
    if (method, medium) not in METHODS:
        raise ValueError("%s: no calibration for method %r in medium %r (there are %s)"
                         % (name, method, medium, ", ".join("%s/%s" % m for m in METHODS)))


def _fluid_rows(method, medium):
    """Flip rates and eta_mb of the resolved rows of one method, for interpolation in log-log."""
    table, _ = membrane_viscosity_table(method=method, medium=medium)
    rate, eta = table["flip_rate_per_ps"], table["eta_mb"]
    keep = (rate > 0) & np.isfinite(eta) & (eta > 0)
    if "resolved" in table:
        keep &= table["resolved"] > 0
    if keep.sum() < 2:
        raise ValueError("calibration: fewer than two usable rows for method %r in medium %r" % (method, medium))
    return rate[keep], eta[keep]


def membrane_viscosity(rate, solvent_viscosity=None, radius=None, method="forced", medium="solvent"):
    """The membrane viscosity eta_mb (amu/ps, i.e. kJ/mol ps/nm^2) at a flip rate (attempts per bond per ps),
    interpolated linearly in log(rate)-log(eta) between the measured rates of ``method`` in ``medium``
    (default: forced, in the solvent; see the module's docstring); ValueError outside them.
    With solvent_viscosity eta0 (amu/(nm ps)) and radius R0 (nm) returns eta*_mb = eta_mb / (eta0 R0) instead."""
    _check_method(method, medium, "membrane_viscosity")
    r, e = _fluid_rows(method, medium)
    rate = float(rate)
    if r[0] * (1 - 1e-12) <= rate <= r[-1] * (1 + 1e-12):
        rate = min(max(rate, r[0]), r[-1])
    else:
        raise ValueError("membrane_viscosity: flip rate %g per ps is outside the calibrated range [%g, %g] (%s, %s)"
                         % (rate, r[0], r[-1], method, medium))
    eta = math.exp(np.interp(math.log(rate), np.log(r), np.log(e)))
    if (solvent_viscosity is None) != (radius is None):
        raise ValueError("membrane_viscosity: give both solvent_viscosity and radius, or neither")
    if solvent_viscosity is not None:
        if not (solvent_viscosity > 0 and radius > 0):
            raise ValueError("membrane_viscosity: solvent_viscosity and radius must be > 0")
        return eta / (solvent_viscosity * radius)
    return eta


def flip_rate(eta_star, solvent_viscosity, radius, method="forced", medium="solvent"):
    """The flip rate (attempts per bond per ps) that gives the reduced membrane viscosity
    eta*_mb = eta_mb / (eta0 R0), for a solvent of viscosity eta0 (amu/(nm ps); flows.srd_viscosity gives it,
    8.70 at the paper's n = 10, alpha = 130 deg, h = 0.1 ps) and a vesicle of radius R0 (nm, e.g.
    analysis.equivalent_radius(area); the paper: 5.7). Inverts the calibration of ``method`` in ``medium``
    (default: forced, in the solvent) in log-log; ValueError outside the measured range of eta_mb, which is
    reported. Its lower end is the floor: faster flips do not make the membrane less viscous."""
    _check_method(method, medium, "flip_rate")
    if not (solvent_viscosity > 0 and radius > 0):
        raise ValueError("flip_rate: solvent_viscosity and radius must be > 0")
    r, e = _fluid_rows(method, medium)
    # Past the floor (eta_mb no longer falls with more flips: the vertices' own motion limits it) the inversion
    # uses the rows up to the first that is not below the one before.
    stop = 1
    while stop < len(e) and e[stop] < e[stop - 1]:
        stop += 1
    r, e = r[:stop], e[:stop]
    if len(e) < 2:
        raise ValueError("flip_rate: the calibration table does not fall with the flip rate")
    eta = float(eta_star) * solvent_viscosity * radius
    if e[-1] * (1 - 1e-12) <= eta <= e[0] * (1 + 1e-12):
        eta = min(max(eta, e[-1]), e[0])   # the ends themselves, up to round-off
    else:
        raise ValueError("flip_rate: eta*_mb = %g (eta_mb = %g amu/ps) is outside the calibrated range "
                         "eta*_mb in [%g, %g] for these eta0 and R0 (%s, %s)" % (
                             eta_star, eta, e[-1] / (solvent_viscosity * radius), e[0] / (solvent_viscosity * radius),
                             method, medium))
    # log(eta) decreases with log(rate): interpolate on the reversed arrays.
    return math.exp(np.interp(math.log(eta), np.log(e[::-1]), np.log(r[::-1])))


def bond_flips(eta_star, solvent_viscosity, radius, step_size, interval=10, method="forced", medium="solvent"):
    """The ``flips`` argument of builders.membrane_force, (attempts_per_bond, interval), for eta*_mb:
    flip passes every ``interval`` MD steps of ``step_size`` ps, each with rate * interval * step_size
    attempts per bond (rate from :func:`flip_rate` with ``method`` and ``medium``). The calibration ran flip
    passes once per collision time (20 steps of 0.005 ps)."""
    if interval < 1 or not step_size > 0:
        raise ValueError("bond_flips: interval must be >= 1 step and step_size > 0 ps")
    return flip_rate(eta_star, solvent_viscosity, radius, method, medium) * interval * step_size, int(interval)
