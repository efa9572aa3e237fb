"""Figures of runs and sweeps (matplotlib with the Agg backend: PNG files, no display needed).

- :func:`shape_and_angle`: asphericity alpha(t) and inclination theta(t) of a run, from a VesicleReporter CSV;
- :func:`phase_diagram`: motion (tank-treading / tumbling) and final shape over two parameters, from sweep rows;
- :func:`velocity_profile`: a measured flow profile against its theory;
- :func:`membrane_viscosity`: the membrane-viscosity calibration, eta*_mb against the flip rate, per method.
"""

import numpy as np

__all__ = ["shape_and_angle", "phase_diagram", "velocity_profile", "membrane_viscosity"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _read(path):
    from . import reporters
    return reporters.read_rows(path)


def shape_and_angle(csv_path, png_path, membrane=0, title=None):
    """alpha(t) and theta(t) of one membrane of a VesicleReporter CSV, against t/tau if the file has it (else t in
    ps), as two stacked panels in ``png_path``. Returns the (time, alpha, theta) arrays plotted."""
    rows = [r for r in _read(csv_path) if int(r.get("membrane", 0) or 0) == membrane]
    if not rows:
        raise ValueError("shape_and_angle: no rows for membrane %d in %s" % (membrane, csv_path))
    use_tau = all(r.get("t_over_tau") not in (None, "") for r in rows)
    t = np.array([float(r["t_over_tau"] if use_tau else r["time_ps"]) for r in rows])
    alpha = np.array([float(r["asphericity"]) for r in rows])
    theta = np.array([float(r["inclination"]) for r in rows])
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(6, 5))
    top.plot(t, alpha, color="tab:blue")
    top.set_ylabel(r"asphericity $\alpha$")
    top.set_ylim(0, 1)
    bottom.plot(t, theta, color="tab:red")
    bottom.axhline(0, color="0.6", lw=0.8)
    bottom.set_ylabel(r"inclination $\theta$ (rad)")
    bottom.set_ylim(-np.pi / 2, np.pi / 2)
    bottom.set_xlabel(r"$t/\tau$" if use_tau else "t (ps)")
    if title:
        top.set_title(title)
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    return t, alpha, theta


def phase_diagram(rows, png_path, x="shear_rate_star", y="eta_mb_star", motion="motion", shape="final_shape",
                  panels=None):
    """The phases of a sweep: one marker per row at (x, y), its form by the motion (o tank-treading, x tumbling,
    . anything else) and its colour by the final shape (discocyte, prolate, oscillating, parachute). ``rows``:
    dicts (e.g. ``sweep.load_results(directory)``) or a CSV path. ``panels``: a column (e.g. "start_shape") whose
    values get one panel each, side by side; None: one panel. Rows at the same (x, y) in a panel (several seeds of
    one point) are drawn side by side along x, centred on it, so that each shows. Returns the panel values drawn."""
    if isinstance(rows, str):
        rows = _read(rows)
    if not rows:
        raise ValueError("phase_diagram: no rows")
    colours = {"discocyte": "tab:blue", "prolate": "tab:red", "oscillating": "tab:purple", "parachute": "tab:green"}
    markers = {"tank-treading": "o", "tumbling": "x"}
    groups = [None] if panels is None else sorted({r[panels] for r in rows})
    xs = sorted({float(r[x]) for r in rows})
    # Side by side within a fifth of the closest spacing of the x values, or 4 % of their range if wider.
    width = (max(0.2 * min(b - a for a, b in zip(xs, xs[1:])), 0.04 * (xs[-1] - xs[0])) if len(xs) > 1 else 0.2)
    plt = _pyplot()
    fig, axes = plt.subplots(1, len(groups), figsize=(6 * len(groups), 5.2), sharey=True, squeeze=False)
    for ax, group in zip(axes[0], groups):
        seen, mine = set(), [r for r in rows if group is None or r[panels] == group]
        counts, placed = {}, {}
        for r in mine:
            counts[(float(r[x]), float(r[y]))] = counts.get((float(r[x]), float(r[y])), 0) + 1
        for r in mine:
            m, s = r.get(motion, ""), r.get(shape, "")
            label = "%s, %s" % (m, s)
            at = (float(r[x]), float(r[y]))
            k, n = placed.get(at, 0), counts[at]
            placed[at] = k + 1
            offset = (k - (n - 1) / 2) * width / max(n - 1, 1)
            ax.scatter(at[0] + offset, at[1], marker=markers.get(m, "."), color=colours.get(s, "0.4"), s=60,
                       label=label if label not in seen else None)
            seen.add(label)
        if group is not None:
            ax.set_title("%s: %s" % (panels.replace("_", " "), group), fontsize=9)
        ax.set_xlabel(x.replace("_", " "))
        # Below the axes, where it covers no point.
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, frameon=False)
    axes[0][0].set_ylabel(y.replace("_", " "))
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    return groups


def velocity_profile(coordinate, velocity, png_path, theory=None, error=None, xlabel="z (nm)",
                     ylabel="v (nm/ps)"):
    """A measured profile (points, with error bars if ``error`` is given) and, if ``theory`` (a function of the
    coordinate) is given, its theory as a line."""
    coordinate = np.asarray(coordinate, dtype=float)
    velocity = np.asarray(velocity, dtype=float)
    if coordinate.shape != velocity.shape or coordinate.ndim != 1 or len(coordinate) == 0:
        raise ValueError("velocity_profile: coordinate and velocity must be 1-D arrays of the same length")
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.errorbar(coordinate, velocity, yerr=error, fmt="o", color="tab:blue", label="measured")
    if theory is not None:
        fine = np.linspace(coordinate.min(), coordinate.max(), 200)
        ax.plot(fine, [theory(c) for c in fine], color="k", lw=1, label="theory")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.legend()
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)
    plt.close(fig)


def membrane_viscosity(png_path, table=None, eta0=8.70, radius=None):
    """eta*_mb = eta_mb / (eta0 R0) against the flip rate (log-log) for every (method, medium) of the calibration
    table (default: the package's, openmmvesicle.calibration), with error bars; rows not used by the calibration
    (resolved = 0) as open markers. R0 defaults to the calibration sphere's (eta_star column as stored).
    Returns the table plotted (as calibration.membrane_viscosity_table gives it)."""
    from . import calibration

    data, _ = calibration.membrane_viscosity_table(table)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    styles = {("forced", "solvent"): ("o", "tab:blue", "forced, in the solvent"),
              ("forced", "none"): ("s", "tab:green", "forced, no solvent"),
              ("relaxation", "none"): ("^", "tab:red", "relaxation, no solvent"),
              ("relaxation", "solvent"): ("v", "tab:purple", "relaxation, in the solvent")}
    methods = data.get("method", np.array(["relaxation"] * len(data["eta_mb"])))
    media = data.get("medium", np.array(["none"] * len(data["eta_mb"])))
    for (method, medium), (marker, colour, label) in styles.items():
        sel = (methods == method) & (media == medium) & (data["flip_rate_per_ps"] > 0)
        if not sel.any():
            continue
        rate = data["flip_rate_per_ps"][sel]
        if radius is None:
            star, err = data["eta_star"][sel], data["eta_star_error"][sel]
        else:
            star, err = data["eta_mb"][sel] / (eta0 * radius), data["eta_mb_error"][sel] / (eta0 * radius)
        used = data["resolved"][sel] > 0
        if used.any():
            ax.errorbar(rate[used], star[used], yerr=err[used], fmt=marker, color=colour, label=label, capsize=2)
        if (~used).any():
            ax.errorbar(rate[~used], star[~used], yerr=err[~used], fmt=marker, color=colour, mfc="none", capsize=2,
                        label=label + " (not used)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"flip rate $\Gamma$ (attempts per bond per ps)")
    ax.set_ylabel(r"$\eta^*_{mb} = \eta_{mb} / (\eta_0 R_0)$")
    ax.axhspan(0.5, 3.0, color="0.92", zorder=0)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(png_path, dpi=120)
    plt.close(fig)
    return data
