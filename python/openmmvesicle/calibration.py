"""Membrane viscosity as a function of the bond-flip rate: the measured calibration (physics.md section 1).

The flip rate Gamma (attempts per bond per ps) sets the membrane's 2D shear viscosity eta_mb: fewer flips, more
viscous. The papers do not tabulate it; ``data/membrane_viscosity.csv`` holds our measurement for the paper's
membrane (about 500 vertices, bonds about 1 nm, kappa = 20 kT, vertex mass 1 amu, kT = 1 kJ/mol), made by
``scripts/calibrate_membrane_viscosity.py`` (see its docstring for the method). eta_mb is a property of the
membrane model alone; the reduced eta*_mb = eta_mb / (eta0 R0) also depends on the solvent viscosity eta0 and
the vesicle size R0, which the functions below take as parameters.

The measured range: flip rates 1 to 30 per ps give eta_mb = 36 to 9 amu/ps (eta*_mb = 0.72 to 0.18 for
eta0 = 8.70 and R0 = 5.83 nm); slower flips were not told apart from a solid network by the method (the
table keeps them, marked resolved = 0) and faster ones were not measured. Outside the range the functions
raise ValueError rather than extrapolate.
"""
import math
import os

import numpy as np

__all__ = ["membrane_viscosity_table", "membrane_viscosity", "flip_rate", "bond_flips"]

_TABLE = os.path.join(os.path.dirname(__file__), "data", "membrane_viscosity.csv")


def membrane_viscosity_table(path=None):
    """The calibration table: (columns, notes). columns maps each CSV column name (flip_rate_per_ps, eta_mb,
    eta_mb_error, eta_star, ...) to a numpy array, rows sorted by flip rate; notes is the list of the file's
    comment lines (parameters of the measurement and the command that made it)."""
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
                rows.append([float(v) for v in line.split(",")])
    if header is None or not rows:
        raise ValueError("membrane_viscosity_table: no data in %s" % path)
    data = np.array(rows)
    data = data[np.argsort(data[:, header.index("flip_rate_per_ps")])]
    return {name: data[:, k] for k, name in enumerate(header)}, notes


def _fluid_rows():
    """Flip rates and eta_mb of the resolved rows of the table (those told apart from a solid network), for
    interpolation in log-log."""
    table, _ = membrane_viscosity_table()
    rate, eta = table["flip_rate_per_ps"], table["eta_mb"]
    keep = (rate > 0) & np.isfinite(eta) & (eta > 0)
    if "resolved" in table:
        keep &= table["resolved"] > 0
    return rate[keep], eta[keep]


def membrane_viscosity(rate, solvent_viscosity=None, radius=None):
    """The membrane viscosity eta_mb (amu/ps, i.e. kJ/mol ps/nm^2) at a flip rate (attempts per bond per ps),
    interpolated linearly in log(rate)-log(eta) between the measured rates (ValueError outside them).
    With solvent_viscosity eta0 (amu/(nm ps)) and radius R0 (nm) returns eta*_mb = eta_mb / (eta0 R0) instead."""
    r, e = _fluid_rows()
    rate = float(rate)
    if r[0] * (1 - 1e-12) <= rate <= r[-1] * (1 + 1e-12):
        rate = min(max(rate, r[0]), r[-1])
    else:
        raise ValueError("membrane_viscosity: flip rate %g per ps is outside the calibrated range [%g, %g]"
                         % (rate, r[0], r[-1]))
    eta = math.exp(np.interp(math.log(rate), np.log(r), np.log(e)))
    if (solvent_viscosity is None) != (radius is None):
        raise ValueError("membrane_viscosity: give both solvent_viscosity and radius, or neither")
    if solvent_viscosity is not None:
        return eta / (solvent_viscosity * radius)
    return eta


def flip_rate(eta_star, solvent_viscosity, radius):
    """The flip rate (attempts per bond per ps) that gives the reduced membrane viscosity
    eta*_mb = eta_mb / (eta0 R0), for a solvent of viscosity eta0 (amu/(nm ps); flows.srd_viscosity gives it,
    8.70 at the paper's n = 10, alpha = 130 deg, h = 0.1 ps) and a vesicle of radius R0 (nm, e.g.
    analysis.equivalent_radius(area); the paper: 5.7). Inverts the calibration in log-log; ValueError outside
    the measured range of eta_mb, which is reported."""
    r, e = _fluid_rows()
    if not (solvent_viscosity > 0 and radius > 0):
        raise ValueError("flip_rate: solvent_viscosity and radius must be > 0")
    if np.any(np.diff(e) >= 0):
        raise ValueError("flip_rate: the calibration table is not monotonic in the flip rate")
    eta = float(eta_star) * solvent_viscosity * radius
    if e[-1] * (1 - 1e-12) <= eta <= e[0] * (1 + 1e-12):
        eta = min(max(eta, e[-1]), e[0])   # the ends themselves, up to round-off
    else:
        raise ValueError("flip_rate: eta*_mb = %g (eta_mb = %g amu/ps) is outside the calibrated range "
                         "eta*_mb in [%g, %g] for these eta0 and R0" % (
                             eta_star, eta, e[-1] / (solvent_viscosity * radius), e[0] / (solvent_viscosity * radius)))
    # log(eta) decreases with log(rate): interpolate on the reversed arrays.
    return math.exp(np.interp(math.log(eta), np.log(e[::-1]), np.log(r[::-1])))


def bond_flips(eta_star, solvent_viscosity, radius, step_size, interval=10):
    """The ``flips`` argument of builders.membrane_force, (attempts_per_bond, interval), for eta*_mb:
    flip passes every ``interval`` MD steps of ``step_size`` ps, each with rate * interval * step_size
    attempts per bond."""
    if interval < 1 or not step_size > 0:
        raise ValueError("bond_flips: interval must be >= 1 step and step_size > 0 ps")
    return flip_rate(eta_star, solvent_viscosity, radius) * interval * step_size, int(interval)
