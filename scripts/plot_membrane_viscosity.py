#!/usr/bin/env python3
"""Draw the membrane-viscosity calibration (eta*_mb against the flip rate, both methods) to a PNG.

    PYTHONPATH=build/lib/python3/dist-packages /usr/bin/python3 scripts/plot_membrane_viscosity.py \\
        [--table python/openmmvesicle/data/membrane_viscosity.csv] [--output docs/membrane_viscosity.png]
"""
import argparse

from openmmvesicle import plots


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--table", default=None, help="calibration table (default: the package's)")
    p.add_argument("--output", default="docs/membrane_viscosity.png")
    args = p.parse_args(argv)
    plots.membrane_viscosity(args.output, args.table)
    print("wrote %s" % args.output)


if __name__ == "__main__":
    main()
