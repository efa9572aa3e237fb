#!/usr/bin/env python3
"""Build the package's membrane-viscosity table (python/openmmvesicle/data/membrane_viscosity.csv) from the
calibration runs of both methods, one row per (method, medium, flip rate), with a ``method`` and a ``medium``
column (openmmvesicle.calibration reads it):

- ``--relaxation FILE ...``: the tables written by ``scripts/calibrate_membrane_viscosity.py --output FILE``
  (method relaxation; medium from each file's name: ``*solvent*`` or else none; their comment lines are carried
  over, their resolved column kept);
- ``--forced FILE ...``: the tables written by ``scripts/calibrate_membrane_viscosity_forced.py --analyse
  --output FILE`` (method forced; medium from each file's name: ``*solvent*`` or else none).

A forced row is resolved (used by openmmvesicle.calibration) when its relative error is at most
``--max-error`` (0.15), the steady-state check passed (the mean driven velocity of the first and the
second half of the pieces agree within 3 combined sigma: the column steady of the analysis) and it is a
linear-response value: extrapolated to zero forcing from at least two amplitudes (``--analyse --amplitudes``;
column forcing_amplitudes) by a form that fits them (chi2 per degree of freedom below 6.6 with three or more).

Example:
    /usr/bin/python3 scripts/make_membrane_viscosity_table.py --relaxation relaxation.csv \\
        --forced forced_none.csv forced_solvent.csv --output python/openmmvesicle/data/membrane_viscosity.csv
"""
import argparse
import csv
import os
import sys

COLUMNS = ["method", "medium", "flip_rate_per_ps", "attempts_per_bond", "interval_steps", "dt_ps", "eta_mb",
           "eta_mb_error", "eta_star", "eta_star_error", "acceptance", "forcing_amplitudes", "resolved"]


def read(paths, label):
    """The rows of each table, each with its medium (from the file's name), and the tables' notes prefixed by
    label and the medium."""
    notes, rows = [], []
    for path in paths:
        medium = "solvent" if "solvent" in os.path.basename(path) else "none"
        comments, lines = [], []
        with open(path) as f:
            for line in f:
                (comments if line.startswith("#") else lines).append(line.rstrip("\n"))
        notes += ["%s, %s: %s" % (label, medium, n.lstrip("# ")) for n in comments]
        rows += [dict(r, medium=medium) for r in csv.DictReader(lines)]
    return notes, rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--relaxation", nargs="+", required=True)
    p.add_argument("--forced", nargs="+", required=True)
    p.add_argument("--output", required=True)
    p.add_argument("--eta0", type=float, default=8.70, help="solvent viscosity of eta_star (amu/(nm ps))")
    p.add_argument("--max-error", type=float, default=0.15, help="largest relative error of a resolved row")
    p.add_argument("--comment", action="append", default=[], help="an extra '#' line (repeatable)")
    args = p.parse_args(argv)
    rnotes, relax = read(args.relaxation, "relaxation")
    rows = [dict(r, method="relaxation", forcing_amplitudes="0") for r in relax]
    fnotes, forced = read(args.forced, "forced")
    for r in forced:
        eta, err, radius = float(r["eta"]), float(r["eta_error"]), float(r["radius"])
        scale = 1.0 / (args.eta0 * radius)
        amplitudes = int(float(r.get("amplitudes", 1)))
        chi2 = float(r.get("chi2", "nan"))
        # with three or more amplitudes the V^2 form must fit them (chi2 per degree of freedom below 6.6: p > 0.01)
        ok = (eta > 0 and err <= args.max_error * eta and float(r["steady"]) > 0 and amplitudes >= 2
              and not chi2 > 6.6)
        rows.append(dict(method="forced", medium=r["medium"], flip_rate_per_ps=r["rate"],
                         attempts_per_bond=r["attempts"], interval_steps="%d" % float(r["interval"]),
                         dt_ps=r["dt"], eta_mb="%.5g" % eta, eta_mb_error="%.3g" % err,
                         eta_star="%.5g" % (eta * scale), eta_star_error="%.3g" % (err * scale),
                         acceptance="%.5f" % float(r["acceptance"]), forcing_amplitudes="%d" % amplitudes,
                         resolved="%d" % ok))
    with open(args.output, "w") as f:
        f.write("# membrane shear viscosity eta_mb against the bond-flip rate, two methods (openmmvesicle.calibration)\n")
        f.write("# eta_mb in amu/ps (kJ/mol ps/nm^2); eta_star = eta_mb/(eta0 R0), eta0 = %g amu/(nm ps), R0 the "
                "sphere's radius 5.8308 nm\n" % args.eta0)
        f.write("# built by: scripts/make_membrane_viscosity_table.py %s\n" % " ".join(argv if argv is not None
                                                                                     else sys.argv[1:]))
        f.write("# forced: scripts/calibrate_membrane_viscosity_forced.py (steady l = 2 toroidal forcing); "
                "resolved = relative error <= %g, steady, and extrapolated to zero forcing from >= 2 amplitudes "
                "(chi2/dof < 6.6 with 3)\n"
                % args.max_error)
        for n in fnotes:
            f.write("# %s\n" % n)
        f.write("# relaxation: scripts/calibrate_membrane_viscosity.py (equilibrium l = 2 toroidal-mode decay), "
                "its tables' notes:\n")
        for n in rnotes:
            f.write("# %s\n" % n)
        for line in args.comment:
            f.write("# %s\n" % line)
        f.write(",".join(COLUMNS) + "\n")
        for r in rows:
            f.write(",".join(str(r[c]) for c in COLUMNS) + "\n")


if __name__ == "__main__":
    main()
