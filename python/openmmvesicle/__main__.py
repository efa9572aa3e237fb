"""The command line: ``python3 -m openmmvesicle shear|capillary|sweep|plot ... --help``.

    python3 -m openmmvesicle shear --shear 0.5 --taus 2            # CSV, VTK frames (--mesh-every), PNG
    python3 -m openmmvesicle capillary --velocity 1.0 --rbc
    python3 -m openmmvesicle shear --shear 1.0 --rbc --viscosity-ratio 5 --checkpoint rbc.chk   # resumable
    python3 -m openmmvesicle sweep --shear 0.5 1.0 1.5 2.0 --taus 1 --directory sweep --workers 2
    python3 -m openmmvesicle plot shear_0.5.csv shear_0.5.png
"""
import argparse
import json
import sys

from . import plots, runs, sweep


def _common(p):
    p.add_argument("--taus", type=float, default=2.0, help="simulated time in units of tau (default 2)")
    p.add_argument("--eta-mb", type=float, default=None, help="reduced membrane viscosity (calibrated)")
    p.add_argument("--flip-rate", type=float, default=30.0, help="bond-flip attempts per bond per ps (default 30)")
    p.add_argument("--vertices", type=int, default=500)
    p.add_argument("--vesicle", default=None, help="a prepared vesicle (npz); default: made once and cached")
    p.add_argument("--output", default=None, help="prefix of the output files")
    p.add_argument("--mesh-every", type=int, default=None, help="VTK frames every this many steps")
    p.add_argument("--platform", default="CPU")
    p.add_argument("--threads", type=int, default=None)
    p.add_argument("--seed", type=int, default=3)
    p.add_argument("--viscosity-ratio", type=float, default=1.0,
                   help="eta_in / eta_out: the solvent inside the membrane its own mass (default 1: one fluid)")
    p.add_argument("--collision", default="SRD", choices=sorted(runs.COLLISIONS),
                   help="the solvent's collision rule (default SRD; '+a': with the angular-momentum correction, "
                        "for a viscosity contrast)")
    p.add_argument("--checkpoint", default=None,
                   help="a checkpoint file: the run resumes from it and saves to it as it goes")


def _shear_run(point):
    """A sweep task: one shear run, its summary as the result (module level, so that it pickles)."""
    run = runs.shear(point["shear"], taus=point["taus"], eta_mb_star=point.get("eta_mb"),
                     flip_rate=point.get("flip_rate", 30.0), vertices=point.get("vertices", 500),
                     vesicle=point.get("vesicle"), output=point["directory"] + "/run", seed=point.get("seed", 3),
                     threads=point.get("threads"), checkpoint=point["directory"] + "/run.chk")
    run.advance()  # an interrupted sweep resumes this run from its last checkpoint
    summary = run.summary()
    summary["tau"] = run.tau
    return summary


def _finish(run, output):
    if run.checkpoint:
        run.advance()  # resumes from the checkpoint, saving it as it goes
    else:
        run.step(run.steps)
    summary = run.summary()
    plots.shape_and_angle(run.csv, output + ".png")
    print(json.dumps(summary, indent=1))
    print("wrote %s and %s.png" % (run.csv, output))


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python3 -m openmmvesicle", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    s = sub.add_parser("shear", help="a vesicle in Lees-Edwards shear")
    s.add_argument("--shear", type=float, default=0.5, help="reduced shear rate gamma* (default 0.5)")
    s.add_argument("--shape", choices=["discocyte", "prolate"], default="discocyte")
    s.add_argument("--rbc", action="store_true", help="an RBC (fixed spring network) instead of a fluid vesicle")
    _common(s)
    c = sub.add_parser("capillary", help="a vesicle or RBC in capillary (Poiseuille) flow")
    c.add_argument("--velocity", type=float, default=1.0, help="reduced mean velocity v_m tau / R_cap (default 1)")
    c.add_argument("--radius", type=float, default=8.0, help="capillary radius (nm, default 8)")
    c.add_argument("--rbc", action="store_true", help="an RBC (fixed spring network) instead of a fluid vesicle")
    _common(c)
    w = sub.add_parser("sweep", help="shear runs over a list of rates (a local pool or a Dask cluster)")
    w.add_argument("--shear", type=float, nargs="+", required=True)
    w.add_argument("--directory", default="sweep")
    w.add_argument("--workers", type=int, default=1)
    w.add_argument("--scheduler", default=None,
                   help="a Dask scheduler address, e.g. tcp://host:8786, or 'local' for a Dask cluster on this machine")
    _common(w)
    p = sub.add_parser("plot", help="alpha(t) and theta(t) of a run's CSV as a PNG")
    p.add_argument("csv")
    p.add_argument("png")
    args = parser.parse_args(argv)
    if args.command == "plot":
        plots.shape_and_angle(args.csv, args.png)
        print("wrote", args.png)
    elif args.command == "shear":
        output = args.output or "shear_%g" % args.shear
        _finish(runs.shear(args.shear, taus=args.taus, eta_mb_star=args.eta_mb, flip_rate=args.flip_rate,
                           vertices=args.vertices, shape=args.shape, vesicle=args.vesicle, output=output,
                           platform=args.platform, threads=args.threads, seed=args.seed,
                           mesh_every=args.mesh_every, rbc=args.rbc, viscosity_ratio=args.viscosity_ratio,
                           checkpoint=args.checkpoint, collision=args.collision), output)
    elif args.command == "capillary":
        output = args.output or "capillary_%g" % args.velocity
        _finish(runs.capillary(args.velocity, taus=args.taus, radius=args.radius, eta_mb_star=args.eta_mb,
                               flip_rate=args.flip_rate, rbc=args.rbc, vertices=args.vertices, vesicle=args.vesicle,
                               output=output, platform=args.platform, threads=args.threads, seed=args.seed,
                               mesh_every=args.mesh_every, viscosity_ratio=args.viscosity_ratio,
                               checkpoint=args.checkpoint, collision=args.collision), output)
    else:
        points = [{"shear": g, "taus": args.taus, "eta_mb": args.eta_mb, "flip_rate": args.flip_rate,
                   "vertices": args.vertices, "vesicle": args.vesicle, "seed": args.seed, "threads": args.threads}
                  for g in args.shear]
        points = [{k: v for k, v in p.items() if v is not None} for p in points]
        rows = sweep.run(_shear_run, points, args.directory, workers=args.workers, scheduler=args.scheduler)
        for r in rows:
            print(r["shear"], r["motion"], r.get("inclination_mean"), r.get("asphericity_mean"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
