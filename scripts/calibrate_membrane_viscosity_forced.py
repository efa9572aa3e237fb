#!/usr/bin/env python3
"""Calibrate the membrane shear viscosity eta_mb against the bond-flip rate by steady forcing (direct rheology).

The membrane of the paper (N = 500 vertices, mean bond 1 nm, kappa = 20 kT, kT = 1 kJ/mol, vertex mass 1 amu;
``openmmvesicle.builders.sphere(500)`` with the area and volume constraints at its own A0 and V0) is driven
by a body force along one toroidal (divergence-free, tangential) field of degree l = 2,

    a_i = A T(r_i),   T(r) = n x grad(3 z^2 - r^2) / R^2 = 6 z (y, -x, 0) / (|r| R^2),

a differential rotation of the two hemispheres in opposite senses (a "spherical Couette" flow of the 2D
film), and the steady velocity it drives is measured: the amplitude V = sum m v.T / sum m T.T of the
vertex velocities along T. This is a rheological measurement (a known stress, a measured strain rate),
unlike the equilibrium relaxation of ``scripts/calibrate_membrane_viscosity.py`` (``method`` relaxation).

Theory. A 2D Newtonian film on a sphere of radius R obeys rho dv/dt = eta (Delta_s v + 2K v) - grad p + f,
and T is an eigenfield: (Delta_s + 2K) T = -(l(l+1) - 2) T / R^2 = -4 T / R^2 (Scriven 1960; Henle and
Levine, PRE 81, 011905 (2010)). In steady state each medium adds its drag, linear in V:

 * ``--medium none`` (no solvent): the vertices carry a Langevin friction gamma (``--friction`` or
   ``--friction-share``, MPCDIntegrator.setFriction: the heat bath), so   A = (4 eta_mb / (rho R^2) + gamma) V;
 * ``--medium solvent`` (the paper's MPCD solvent, n = 10, alpha = 130 deg, h = 0.1, inside and outside):
   the Stokes flows driven by a toroidal surface velocity of degree l pull back with the tractions
   (l + 2) eta0 v / R (outside) and (l - 1) eta0 v / R (inside), 5 eta0 v / R for l = 2 (Lamb's solution), so

       rho A = (4 eta_mb / R^2 + 5 eta0 / R) V,   eta*_mb = eta_mb / (eta0 R) = (rho A R / (eta0 V) - 5) / 4,

   eta0 from flows.srd_viscosity (8.70). This eta_mb includes whatever the vertices' own SRD collisions add:
   it is the membrane viscosity a vesicle in the paper's runs has.

rho = N m / A0 is the film's mass per area. The forcing is applied as a velocity kick A T dt_k every
``--stride`` steps (dt_k = stride dt, far below the mode's relaxation time): the measured V is the mean of
the amplitudes just before and just after the kicks. A is set per rate so that the driven peak surface
velocity is about ``--velocity`` (nm/ps), a membrane strain rate of order 0.03/ps, that of the paper's
tank-treading at gamma* ~ 1; ``--amplitude-factor`` scales it (the linearity check).

Resumable pieces. Each (medium, rate, seed) run lives in DIRECTORY/<medium>/rate<G>_seed<S>/: an
equilibration piece, then production pieces of ``--piece-ps`` ps, each saving its amplitude series
(piece_K.npz) and a checkpoint (openmmvesicle.io.save_checkpoint); a re-run does only the pieces that are
missing, so ``--pieces`` can be raised later to extend the runs. ``--analyse`` pools what is there:
eta_mb from the mean V over all production pieces after the first ``--skip`` of them (the start of the
steady state), with a block error (one block per piece; the pieces are long against the correlation time).

Units: nm, ps, amu, kJ/mol; eta_mb in amu/ps (= kJ/mol ps/nm^2).

Example (each piece is saved when it ends; costs: docs/membrane-viscosity.md):
    PYTHONPATH=build/lib/python3/dist-packages /usr/bin/python3 scripts/calibrate_membrane_viscosity_forced.py \\
        --medium none --rates 0.1 1 10 --pieces 4 --directory /tmp/forced
    ... --analyse --output forced.csv
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np
import openmm

import openmmvesicle as ov
from openmmvesicle.analysis import toroidal_fields

KB = openmm.unit.MOLAR_GAS_CONSTANT_R.value_in_unit(openmm.unit.kilojoule_per_mole / openmm.unit.kelvin)
NM, PS = openmm.unit.nanometer, openmm.unit.picosecond
MODE = 4          # index of 3z^2 - r^2 among toroidal_fields' l = 2 harmonics
H, ALPHA, DENSITY = 0.1, 130.0, 10.0


def solvent_viscosity(kT):
    """eta0 (amu/(nm ps)) of the paper's solvent (n = 10, alpha = 130 deg, h = 0.1 ps, mass 1 amu) at kT."""
    return ov.flows.srd_viscosity(DENSITY, kT, 1.0, H, math.radians(ALPHA))[2]


def membrane_eta(friction_per_area, radius, eta0):
    """eta_mb from the measured friction per area of the l = 2 mode, the solvent's drag (eta0 > 0) subtracted:
    the inverse of flows.toroidal_mode_friction."""
    return (friction_per_area - ov.flows.toroidal_mode_friction(2, radius, 0.0, eta0)) \
        / ov.flows.toroidal_mode_friction(2, radius, 1.0)


def guess_viscosity(rate):
    """A rough eta_mb(Gamma) (amu/ps) to size the forcing: the relaxation calibration's trend, 1/Gamma at small rates."""
    return 8.0 + 30.0 / max(rate, 1e-3) ** 0.7


def run_directory(args, rate, seed):
    return os.path.join(args.directory, args.medium, "rate%g_seed%d" % (rate, seed))


def setup(args, rate, seed):
    """The System, integrator and Context of one run (the membrane at the box centre), and its constants."""
    x, t = ov.builders.sphere(args.vertices)
    area0 = ov.mesh.area(x, t)
    radius = math.sqrt(area0 / (4 * math.pi))
    n = len(x)
    if args.medium == "none":
        box = [float(math.ceil(2 * np.ptp(x, axis=0).max() + 4))] * 3
    else:
        box = [args.box] * 3
    interval = int(round(H / args.dt))          # flips once per collision time, as in openmmvesicle.runs
    flips = (rate * interval * args.dt, interval) if rate > 0 else None
    system, x, force = ov.builders.vesicle_system(x, t, box, mass=args.mass, kT=args.kT, kappa=args.kappa,
                                                  flips=flips)
    force.setBondFlipSeed(seed)
    if args.medium == "none":
        # collisions that do nothing (rotation angle 1e-9 rad, no thermostat): the System's particles take part in
        # the SRD collisions even without solvent, which would add a collisional viscosity
        integrator = ov.MPCDIntegrator(args.kT, 1.0, 1e-9, args.dt)
        integrator.setSolventDensity(0)
    else:
        integrator = ov.MPCDIntegrator(args.kT, H, math.radians(ALPHA), args.dt)
        integrator.setSolventDensity(DENSITY)
        integrator.setThermostat(True)
    integrator.setRandomNumberSeed(seed)
    platform = openmm.Platform.getPlatformByName(args.platform)
    props = {"Threads": str(args.threads)} if args.platform == "CPU" else {}
    context = openmm.Context(system, integrator, platform, props)
    context.setPositions(x)
    context.setVelocitiesToTemperature(args.kT / KB, seed)
    m = np.full(n, args.mass)
    consts = dict(n=n, area0=area0, radius=radius, rho=n * args.mass / area0, box=box,
                  attempts=flips[0] if flips else 0.0, interval=interval)
    return context, integrator, force, m, consts


def friction(args, rate, consts):
    """Medium none: the Langevin friction (1/ps), --friction or --friction-share times the film's own drag.

    The heat the forcing puts in grows as eta V^2 and the friction removes it at a rate proportional to
    gamma: a friction that is a fixed share of the viscous drag 4 eta / (rho R^2) keeps the vertices' excess
    temperature the same at every rate (about 1 % at the defaults)."""
    if args.friction is not None:
        return args.friction
    return args.friction_share * ov.flows.toroidal_mode_friction(2, consts["radius"], guess_viscosity(rate)) \
        / consts["rho"]


def forcing_amplitude(args, rate, consts):
    """A (nm/ps^2) such that the driven peak surface velocity is about --velocity (times --amplitude-factor)."""
    rho, r = consts["rho"], consts["radius"]
    eta0 = solvent_viscosity(args.kT) if args.medium == "solvent" else 0.0
    drag = ov.flows.toroidal_mode_friction(2, r, guess_viscosity(rate), eta0) / rho      # 1/ps
    if args.medium == "none":
        drag += friction(args, rate, consts)
    peak = 3.0 / r                                        # max |T| on the sphere (6 sin cos / R)
    return args.amplitude_factor * args.velocity / peak * drag


def state_arrays(context):
    s = context.getState(getPositions=True, getVelocities=True)
    return (np.asarray(s.getPositions(asNumpy=True).value_in_unit(NM)),
            np.asarray(s.getVelocities(asNumpy=True).value_in_unit(NM / PS)))


def drive(context, integrator, m, consts, amplitude, steps, args):
    """Run steps MD steps with the kick every --stride steps; returns the series (before, after, T_kin)."""
    stride = args.stride
    kick_dt = stride * args.dt
    nrec = steps // stride
    before, after, tkin = np.empty(nrec), np.empty(nrec), np.empty(nrec)
    dof = 3 * consts["n"] - 3
    for i in range(nrec):
        integrator.step(stride)
        x, v = state_arrays(context)
        T = toroidal_fields(x, m, 2, consts["radius"], harmonics=[MODE])[0]
        norm = np.einsum("i,ij,ij->", m, T, T)
        a = np.einsum("i,ij,ij->", m, T, v) / norm
        v = v + amplitude * kick_dt * T
        before[i], after[i] = a, a + amplitude * kick_dt
        u = v - (a + amplitude * kick_dt) * T
        u -= (m[:, None] * u).sum(axis=0) / m.sum()
        tkin[i] = np.einsum("i,ij,ij->", m, u, u) / (dof * args.kT)
        context.setVelocities(v)
    return before, after, tkin


def run_pieces(args, rate, seed, log=sys.stderr):
    """Do the missing pieces of one (medium, rate, seed) run; each saves its series and a checkpoint."""
    d = run_directory(args, rate, seed)
    os.makedirs(d, exist_ok=True)
    info_path = os.path.join(d, "run.json")
    chk = os.path.join(d, "checkpoint.chk")
    context, integrator, force, m, consts = setup(args, rate, seed)
    if os.path.exists(info_path):
        info = json.load(open(info_path))
        amplitude = info["amplitude"]
    else:
        amplitude = forcing_amplitude(args, rate, consts)
        info = dict(consts, medium=args.medium, rate=rate, seed=seed, amplitude=amplitude, dt=args.dt,
                    stride=args.stride, friction=friction(args, rate, consts) if args.medium == "none" else 0.0,
                    piece_ps=args.piece_ps, kT=args.kT, mass=args.mass, kappa=args.kappa, pieces=0,
                    equilibrated=False, wall=0.0, command=" ".join(sys.argv))
    done = info["pieces"]
    if done >= args.pieces and info["equilibrated"]:
        return
    if info["equilibrated"]:
        ov.io.load_checkpoint(context, chk)
    if args.medium == "none":
        integrator.setFriction(info["friction"])
    steps = int(round(info["piece_ps"] / args.dt))
    steps -= steps % args.stride
    if not info["equilibrated"]:
        start = time.time()
        if args.medium == "none":
            integrator.setFriction(1.0)
            integrator.step(int(round(args.equilibrate / args.dt)))
            integrator.setFriction(info["friction"])
        else:
            integrator.step(int(round(args.equilibrate / args.dt)))
        ov.io.save_checkpoint(context, chk)
        info["equilibrated"] = True
        info["wall"] += time.time() - start
        ov.io.write_atomic(info_path, json.dumps(info, indent=1).encode())
    while info["pieces"] < args.pieces:
        k = info["pieces"]
        start = time.time()
        f0 = force.getBondFlipStatistics(context)
        before, after, tkin = drive(context, integrator, m, consts, amplitude, steps, args)
        f1 = force.getBondFlipStatistics(context)
        wall = time.time() - start
        path = os.path.join(d, "piece_%d.npz" % k)
        tmp = path + ".tmp.npz"
        np.savez(tmp, before=before, after=after, tkin=tkin, flips=np.array([f1[0] - f0[0], f1[1] - f0[1]]),
                 wall=wall)
        os.replace(tmp, path)
        ov.io.save_checkpoint(context, chk)
        info["pieces"] = k + 1
        info["wall"] += wall
        ov.io.write_atomic(info_path, json.dumps(info, indent=1).encode())
        print("  %s rate %g seed %d piece %d: %.1f s (%.2f ms/step), V = %.4f (before %.4f), T_kin/kT %.4f, "
              "acceptance %.4f" % (args.medium, rate, seed, k, wall, 1e3 * wall / steps,
                                   0.5 * (before.mean() + after.mean()), before.mean(), tkin.mean(),
                                   (f1[1] - f0[1]) / max(1, f1[0] - f0[0])), file=log, flush=True)


def analyse_rate(args, rate):
    """Pool the pieces of every seed of one rate: eta_mb and its block error, or None if no pieces yet."""
    velocities, tk, infos, wall, acc = [], [], [], 0.0, [0, 0]
    for seed in args.seeds:
        d = run_directory(args, rate, seed)
        if not os.path.exists(os.path.join(d, "run.json")):
            continue
        info = json.load(open(os.path.join(d, "run.json")))
        infos.append(info)
        wall += info["wall"]
        for k in range(args.skip, info["pieces"]):
            p = np.load(os.path.join(d, "piece_%d.npz" % k))
            velocities.append(0.5 * (p["before"].mean() + p["after"].mean()))
            tk.append(p["tkin"].mean())
            acc[0] += int(p["flips"][0])
            acc[1] += int(p["flips"][1])
    if len(velocities) < 2:
        return None
    info = infos[0]
    v = np.array(velocities)
    vm, ve = v.mean(), v.std(ddof=1) / math.sqrt(len(v))
    # steady state: the first and the second half of the pieces agree within 3 combined sigma (the pieces of
    # all seeds in order; with fewer than 4 pieces the check cannot be made and fails)
    half = len(v) // 2
    steady = len(v) >= 4 and abs(v[:half].mean() - v[half:].mean()) <= 3 * math.hypot(
        v[:half].std(ddof=1) / math.sqrt(half), v[half:].std(ddof=1) / math.sqrt(len(v) - half))
    A, rho, r = info["amplitude"], info["rho"], info["radius"]
    eta0 = solvent_viscosity(info["kT"])

    def eta_of(vel):      # the Langevin friction (medium none) or the solvent's drag (solvent) taken off
        if args.medium == "none":
            return membrane_eta(rho * (A / vel - info["friction"]), r, 0.0)
        return membrane_eta(rho * A / vel, r, eta0)
    eta = eta_of(vm)
    err = abs(eta_of(vm - ve) - eta_of(vm + ve)) / 2
    return dict(rate=rate, eta=eta, eta_error=err, velocity=vm, velocity_error=ve, blocks=len(v),
                amplitude=A, rho=rho, radius=r, eta0=eta0, tkin=float(np.mean(tk)),
                acceptance=acc[1] / acc[0] if acc[0] else float("nan"), wall=wall, seeds=len(infos),
                attempts=info["attempts"], interval=info["interval"], dt=info["dt"],
                piece_ps=info["piece_ps"], friction=info["friction"], steady=int(steady),
                first_half_velocity=v[:half].mean(), second_half_velocity=v[half:].mean())


def zero_amplitude(results):
    """The linear-response eta_mb from runs of one rate at several forcing amplitudes: a weighted straight-line
    fit of eta against V^2 (V the driven velocity; the steady viscosity is even in the strain rate, so its first
    correction goes as V^2), extrapolated to V = 0 (at slow flips the forced membrane thickens with the strain
    rate). results: analyse_rate dicts. Returns (eta0, its error, d eta / d V^2, chi2 per dof): with one run its
    eta and error. The error is the fit's and half the extrapolation from the smallest V, in quadrature."""
    v = np.array([r["velocity"] for r in results])
    e = np.array([r["eta"] for r in results])
    s = np.array([r["eta_error"] for r in results])
    if len(results) == 1:
        return e[0], s[0], 0.0, float("nan")
    w = 1 / s ** 2
    m = np.column_stack([np.ones_like(v), v * v])
    cov = np.linalg.inv(m.T @ (w[:, None] * m))
    coef = cov @ (m.T @ (w * e))
    chi2 = float((w * (e - m @ coef) ** 2).sum() / max(1, len(v) - 2)) if len(v) > 2 else float("nan")
    # The form is a leading-order one: half the step from the smallest-amplitude run to the extrapolation is
    # added (in quadrature) to the statistical error as the uncertainty of the form.
    form = abs(e[np.argmin(v)] - coef[0]) / 2
    return coef[0], math.hypot(math.sqrt(cov[0, 0]), form), coef[1], chi2


def two_sizes(small, large):
    """Separate the membrane's drag from the solvent's with two vesicle sizes at one rate (medium solvent).

    small, large: (R, eta_mb, its error, eta0) of each size, eta_mb as this script gives it (Lamb's 5 eta0 / R
    subtracted; from one amplitude or extrapolated to zero forcing). The friction of the mode per area,
    f = 4 eta_mb / R^2 + 5 eta0 / R, is then solved as f = 4 eta / R^2 + c eta0 / R for the membrane's eta and
    the solvent's coefficient c (5 for Lamb's continuum). Returns (eta, its error, c, its error)."""
    (r1, eta1, e1, eta0), (r2, eta2, e2, _) = small, large
    friction = ov.flows.toroidal_mode_friction
    f = np.array([friction(2, r1, eta1, eta0), friction(2, r2, eta2, eta0)])
    m = np.array([[friction(2, r1, 1.0), eta0 / r1], [friction(2, r2, 1.0), eta0 / r2]])
    inv = np.linalg.inv(m)
    eta, c = inv @ f
    cov = inv @ np.diag([friction(2, r1, e1) ** 2, friction(2, r2, e2) ** 2]) @ inv.T
    return eta, math.sqrt(cov[0, 0]), c, math.sqrt(cov[1, 1])


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    p.add_argument("--medium", choices=["none", "solvent"], default="none")
    p.add_argument("--rates", type=float, nargs="+", required=True, help="flip rates, attempts per bond per ps")
    p.add_argument("--seeds", type=int, nargs="+", default=[1])
    p.add_argument("--directory", required=True, help="where the pieces and checkpoints go")
    p.add_argument("--pieces", type=int, default=4, help="production pieces per run (default 4)")
    p.add_argument("--piece-ps", type=float, default=100.0, help="length of a piece (ps, default 100)")
    p.add_argument("--equilibrate", type=float, default=20.0, help="equilibration before the forcing (ps)")
    p.add_argument("--skip", type=int, default=1, help="pieces left out of the analysis at the start (default 1)")
    p.add_argument("--analyse", action="store_true", help="analyse the pieces there are instead of running")
    p.add_argument("--two-sizes-amplitudes", nargs="+", default=None, metavar="DIRECTORY",
                   help="with --two-sizes: the larger vesicle's runs at other amplitudes (its zero-forcing limit is "
                        "then used, as --amplitudes does for this directory's)")
    p.add_argument("--amplitudes", nargs="+", default=None, metavar="DIRECTORY",
                   help="with --analyse: directories of the same runs at other --amplitude-factor; eta_mb is then "
                        "the weighted linear fit of eta against V^2 extrapolated to V = 0 (column eta; eta_single is "
                        "this directory's own)")
    p.add_argument("--two-sizes", default=None, metavar="DIRECTORY2",
                   help="with --analyse and --medium solvent: a directory of the same runs with a larger vesicle "
                        "(--vertices 1000 --box 28 there); prints eta_mb and the solvent's drag coefficient c "
                        "(rho A / V = 4 eta_mb / R^2 + c eta0 / R) from the two sizes")
    p.add_argument("--output", default=None, help="with --analyse: CSV of the results (eta_mb per rate)")
    p.add_argument("--velocity", type=float, default=0.15, help="target peak driven surface velocity (nm/ps)")
    p.add_argument("--amplitude-factor", type=float, default=1.0, help="scale the forcing (linearity check)")
    p.add_argument("--friction", type=float, default=None, help="medium none: Langevin friction (1/ps)")
    p.add_argument("--friction-share", type=float, default=0.25,
                   help="medium none, without --friction: the friction as a share of the film's estimated drag "
                        "4 eta / (rho R^2) (default 0.25)")
    p.add_argument("--box", type=float, default=20.0, help="medium solvent: cubic box edge (nm)")
    p.add_argument("--stride", type=int, default=2, help="MD steps between kicks (default 2)")
    p.add_argument("--dt", type=float, default=0.005)
    p.add_argument("--platform", default="CPU", choices=["CPU", "Reference"])
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--vertices", type=int, default=500)
    p.add_argument("--kappa", type=float, default=20.0)
    p.add_argument("--kT", type=float, default=1.0)
    p.add_argument("--mass", type=float, default=1.0)
    args = p.parse_args(argv)
    if args.analyse:
        commands = sorted({json.load(open(os.path.join(run_directory(args, r, sd), "run.json")))["command"]
                           .replace(os.path.dirname(os.path.abspath(__file__)) + os.sep, "scripts/")
                           for r in args.rates for sd in args.seeds
                           if os.path.exists(os.path.join(run_directory(args, r, sd), "run.json"))})
        commands = " ; ".join(commands)
        rows = [r for r in (analyse_rate(args, rate) for rate in args.rates) if r is not None]
        for r in rows:
            print("%s rate %g: eta_mb = %.3f +- %.3f amu/ps (eta* = %.4f +- %.4f at eta0 = %.3f, R0 = %.4f), "
                  "V = %.5f +- %.5f (%d blocks), T_kin/kT %.4f, acceptance %.4f, %.0f s"
                  % (args.medium, r["rate"], r["eta"], r["eta_error"], r["eta"] / (r["eta0"] * r["radius"]),
                     r["eta_error"] / (r["eta0"] * r["radius"]), r["eta0"], r["radius"], r["velocity"],
                     r["velocity_error"], r["blocks"], r["tkin"], r["acceptance"], r["wall"]))
        if args.amplitudes:
            # runs at other forcing amplitudes (--amplitude-factor) in other directories: the V -> 0 limit
            for r in rows:
                same = [r] + [q for q in (analyse_rate(argparse.Namespace(**dict(vars(args), directory=d)), r["rate"])
                                          for d in args.amplitudes) if q is not None]
                eta, err, slope, chi2 = zero_amplitude(same)
                r["eta_single"], r["eta_single_error"] = r["eta"], r["eta_error"]
                r["eta"], r["eta_error"], r["eta_slope"], r["amplitudes"] = eta, err, slope, len(same)
                r["chi2"] = chi2
                print("%s rate %g, %d amplitudes (V = %s): eta_mb(V -> 0) = %.3f +- %.3f amu/ps (eta* = %.4f +- %.4f), "
                      "d eta / d V^2 = %.0f, chi2/dof %.2f; at the largest V: %.3f +- %.3f"
                      % (args.medium, r["rate"], len(same), " ".join("%.3f" % q["velocity"] for q in same), eta, err,
                         eta / (r["eta0"] * r["radius"]), err / (r["eta0"] * r["radius"]), slope, chi2,
                         r["eta_single"], r["eta_single_error"]))
        if args.two_sizes:
            other = argparse.Namespace(**dict(vars(args), directory=args.two_sizes))
            for r in rows:
                big = analyse_rate(other, r["rate"])
                if big is None:
                    continue
                if args.two_sizes_amplitudes:
                    same = [big] + [q for q in (analyse_rate(argparse.Namespace(**dict(vars(args), directory=d)),
                                                             r["rate"]) for d in args.two_sizes_amplitudes)
                                    if q is not None]
                    big["eta"], big["eta_error"] = zero_amplitude(same)[:2]
                eta, eta_err, c, c_err = two_sizes((r["radius"], r["eta"], r["eta_error"], r["eta0"]),
                                                   (big["radius"], big["eta"], big["eta_error"], big["eta0"]))
                print("two sizes, rate %g: R = %.3f and %.3f nm: eta_mb = %.2f +- %.2f amu/ps, solvent drag "
                      "coefficient c = %.3f +- %.3f (Lamb: 5)" % (r["rate"], r["radius"], big["radius"], eta, eta_err,
                                                                c, c_err))
        if args.output and rows:
            keys = list(rows[0].keys())
            with open(args.output, "w") as f:
                f.write("# medium %s, %d vertices, kappa %g kT, kT %g, vertex mass %g, dt %g ps, kicks every %d steps, "
                        "pieces of %g ps, the first %d left out; analysis: %s\n"
                        % (args.medium, args.vertices, args.kappa, args.kT, args.mass, rows[0]["dt"], args.stride,
                           rows[0]["piece_ps"], args.skip, " ".join(["calibrate_membrane_viscosity_forced.py"] +
                                                                   list(argv if argv is not None else sys.argv[1:]))))
                f.write("# runs: %s\n" % commands)
                f.write(",".join(keys) + "\n")
                for r in rows:
                    f.write(",".join("%.6g" % r[k] for k in keys) + "\n")
        return
    for rate in args.rates:
        for seed in args.seeds:
            run_pieces(args, rate, seed)


if __name__ == "__main__":
    main()
