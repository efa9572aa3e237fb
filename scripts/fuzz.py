#!/usr/bin/env python3
"""Fuzzing of every reader of the plugin: the XML proxies (a System holding a MembraneForce, an MPCDIntegrator, a
State), the Context checkpoint under MPCDIntegrator (whole, and with the damage inside the integrator's framed part
and its frame then repaired, so that the checks behind the checksum are reached too), the Context checkpoint under a
VerletIntegrator with flips (OpenMM's own part: positions, velocities, box), and the plugin's checkpoints
(MembraneForce.createCheckpoint and openmmvesicle's whole-Context checkpoint, raw and re-framed).

XML is read with openmmvesicle.io.deserialize (which checks well-formedness before OpenMM's parser: OpenMM 7.7's
irrXML reads past the end of a document cut inside a tag, a segmentation fault under AddressSanitizer); with
--openmm-parser, with openmm.XmlSerializer.deserialize alone.

Each corruption (random bytes changed, lines cut, numbers replaced by NaN/inf/huge/negative values, truncation) is
loaded and stepped in a child process. The child must exit normally: a Python exception is fine (the reader
refused the input), a signal, an abort or a hang (timeout) is a failure. Several corruptions run in one child; the
child prints a line before and after each one, so that a crash names its culprit, which is then re-run alone to
confirm it.

    PYTHONPATH=build/lib/python3/dist-packages /usr/bin/python3 scripts/fuzz.py --cases 2000 --jobs 2

prints a summary and exits with status 1 if any corruption crashed or hung. The CI test
(tests/python/test_fuzz.py) runs a few hundred of them.
"""
import argparse
import json
import math
import os
import random
import re
import resource
import struct
import subprocess
import sys
import time

TARGETS = ("system_xml", "integrator_xml", "state_xml", "mpcd_checkpoint", "mpcd_checkpoint_reframed",
           "verlet_checkpoint", "membrane_checkpoint", "membrane_checkpoint_reframed", "bundle", "bundle_reframed")
BAD_NUMBERS = ("nan", "inf", "-inf", "1e308", "-1e308", "1e30", "-1", "-1e9", "0", "2147483647", "-2147483648",
               "4294967296", "1e-300", "3.5")
MPCD_MAGIC = (0x7065747344435050).to_bytes(8, "little")   # MPCDStep's frame ("PPCDstep")
FRAME = struct.Struct("<8sqQQ")                           # magic, format, payload length, FNV-1a checksum
STEPS = 25
MEMORY_LIMIT = 6 << 30                                     # bytes of address space per child


def fnv1a(data):
    """The 64-bit FNV-1a hash (the checksum of internal/CheckpointIO.h), for re-framing damaged payloads."""
    h = 0xcbf29ce484222325
    for b in data:
        h = ((h ^ b) * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


class Fixture:
    """The good inputs: a 42-vertex flipping vesicle in an 8 nm box of solvent (n = 3), after 30 steps."""

    def __init__(self, platform="CPU"):
        import numpy as np
        import openmm
        import openmmvesicle as ov
        from openmmvesicle import builders
        self.np, self.openmm, self.ov = np, openmm, ov
        self.platform = openmm.Platform.getPlatformByName(platform)
        v, t = builders.sphere(42)
        self.system, self.x, self.force = builders.vesicle_system(v, t, (8.0, 8.0, 8.0), flips=(3.0, 5))
        self.force.setBondFlipSeed(3)
        context = self.mpcd_context(self.system)
        context.setPositions(self.x)
        context.setVelocitiesToTemperature(120.0, 1)
        context.getIntegrator().step(30)
        self.mpcd_checkpoint = bytes(context.createCheckpoint())
        self.state_xml = openmm.XmlSerializer.serialize(context.getState(getPositions=True, getVelocities=True,
                                                                          getParameters=True))
        self.bundle = bytes(ov.createContextCheckpoint(context))
        self.system_xml = openmm.XmlSerializer.serialize(self.system)
        self.integrator_xml = openmm.XmlSerializer.serialize(self.integrator())
        verlet = self.verlet_context()
        verlet.setPositions(self.x)
        verlet.setVelocitiesToTemperature(120.0, 2)
        verlet.getIntegrator().step(30)
        self.verlet_checkpoint = bytes(verlet.createCheckpoint())
        self.membrane_checkpoint = bytes(self.force.createCheckpoint(verlet))
        del context, verlet

    def integrator(self):
        integrator = self.ov.MPCDIntegrator(1.0, 0.1, math.radians(130), 0.005)
        integrator.setSolventDensity(3)
        integrator.setRandomNumberSeed(7)
        integrator.setThermostat(True)
        return integrator

    def mpcd_context(self, system, integrator=None):
        return self.openmm.Context(system, integrator or self.integrator(), self.platform)

    def verlet_context(self):
        return self.openmm.Context(self.system, self.openmm.VerletIntegrator(0.001), self.platform)


def corrupt_text(text, rng):
    """One of: a number replaced by a bad value, lines cut, bytes changed, the text cut short."""
    kind = rng.randrange(4)
    if kind == 0:
        numbers = list(re.finditer(r'="(-?[0-9][^"]*)"', text))
        out = text
        for m in sorted(rng.sample(numbers, min(len(numbers), 1 + rng.randrange(3))), key=lambda m: -m.start()):
            out = out[:m.start(1)] + rng.choice(BAD_NUMBERS) + out[m.end(1):]
        return out
    if kind == 1:
        lines = text.split("\n")
        for _ in range(1 + rng.randrange(3)):
            i = rng.randrange(len(lines))
            if rng.random() < 0.5:
                del lines[i]
            else:
                lines[i] = lines[i][:rng.randrange(len(lines[i]) + 1)]
        return "\n".join(lines)
    if kind == 2:
        b = bytearray(text.encode())
        for _ in range(1 + rng.randrange(8)):
            b[rng.randrange(len(b))] = rng.randrange(32, 127)
        return b.decode()
    return text[:rng.randrange(len(text))]


def corrupt_bytes(data, rng, start=0):
    """One of: random bytes changed, an aligned 8-byte value replaced by a bad double or integer, a 4-byte value
    replaced by a bad integer, the data cut short. Only bytes from start on are touched."""
    b = bytearray(data)
    kind = rng.randrange(4)
    n = len(b) - start
    if kind == 0:
        for _ in range(1 + rng.randrange(8)):
            b[start + rng.randrange(n)] = rng.randrange(256)
    elif kind == 1:
        for _ in range(1 + rng.randrange(3)):
            at = start + rng.randrange(max(1, n // 8)) * 8
            value = rng.choice([float("nan"), float("inf"), -float("inf"), 1e308, -1e308, 1e30, -1.0, -1e9, 0.0])
            b[at:at + 8] = struct.pack("<d", value) if rng.random() < 0.7 else \
                struct.pack("<q", rng.choice([-1, -2 ** 62, 2 ** 62, 2 ** 31, 0]))
            del b[len(data):]
    elif kind == 2:
        for _ in range(1 + rng.randrange(3)):
            at = start + rng.randrange(max(1, n // 4)) * 4
            b[at:at + 4] = struct.pack("<i", rng.choice([-1, -2 ** 31, 2 ** 31 - 1, 1 << 20, 0]))
            del b[len(data):]
    else:
        del b[start + rng.randrange(n):]
    return bytes(b)


def reframe(data, at, rng):
    """Damage the payload of the frame that starts at offset at and write a frame that fits it again (length and
    checksum), so that the reader gets past its checksum to the checks of the values themselves."""
    magic, fmt, length, _ = FRAME.unpack_from(data, at)
    begin = at + FRAME.size
    payload = data[begin:begin + length]
    damaged = corrupt_bytes(payload, rng)
    return data[:at] + FRAME.pack(magic, fmt, len(damaged), fnv1a(damaged)) + damaged + data[begin + length:]


# How XML is read: openmmvesicle.io.deserialize (well-formedness checked first), or with --openmm-parser OpenMM's
# XmlSerializer.deserialize alone, whose parser reads past the end of a cut document (AddressSanitizer: SEGV).
DESERIALIZE = "ov"


def run_case(fix, target, seed):
    """Corrupt the good input of target with the seed, load it and step. Returns None or the exception's text."""
    if target == "selftest":
        # The harness's own check (tests/python/test_fuzz.py): seed 3 crashes (SIGSEGV), seed 5 hangs, others pass.
        if seed == 3:
            os.kill(os.getpid(), 11)
        if seed == 5:
            time.sleep(1e6)
        return None
    rng = random.Random("%s-%d" % (target, seed))
    openmm, ov = fix.openmm, fix.ov
    deserialize = ov.io.deserialize if DESERIALIZE == "ov" else openmm.XmlSerializer.deserialize
    try:
        if target == "system_xml":
            system = deserialize(corrupt_text(fix.system_xml, rng))
            context = fix.mpcd_context(system)
            context.setPositions(fix.x)
            context.getIntegrator().step(STEPS)
        elif target == "integrator_xml":
            integrator = deserialize(corrupt_text(fix.integrator_xml, rng))
            context = openmm.Context(fix.system, integrator, fix.platform)
            context.setPositions(fix.x)
            context.getIntegrator().step(STEPS)
        elif target == "state_xml":
            state = deserialize(corrupt_text(fix.state_xml, rng))
            context = fix.mpcd_context(fix.system)
            context.setPositions(fix.x)
            context.setState(state)
            context.getIntegrator().step(STEPS)
        elif target in ("mpcd_checkpoint", "mpcd_checkpoint_reframed"):
            good = fix.mpcd_checkpoint
            at = good.find(MPCD_MAGIC)
            data = reframe(good, at, rng) if target.endswith("reframed") else corrupt_bytes(good, rng)
            context = fix.mpcd_context(fix.system)
            context.loadCheckpoint(data)
            context.getIntegrator().step(STEPS)
        elif target == "verlet_checkpoint":
            context = fix.verlet_context()
            context.loadCheckpoint(corrupt_bytes(fix.verlet_checkpoint, rng))
            fix.force.loadCheckpoint(context, fix.membrane_checkpoint)
            context.getIntegrator().step(STEPS)
        elif target in ("membrane_checkpoint", "membrane_checkpoint_reframed"):
            good = fix.membrane_checkpoint
            data = reframe(good, 0, rng) if target.endswith("reframed") else corrupt_bytes(good, rng)
            context = fix.verlet_context()
            context.loadCheckpoint(fix.verlet_checkpoint)
            fix.force.loadCheckpoint(context, data)
            context.getIntegrator().step(STEPS)
        elif target in ("bundle", "bundle_reframed"):
            good = fix.bundle
            data = reframe(good, 0, rng) if target.endswith("reframed") else corrupt_bytes(good, rng)
            context = fix.mpcd_context(fix.system)
            ov.loadContextCheckpoint(context, data)
            context.getIntegrator().step(STEPS)
        else:
            raise ValueError("unknown target " + target)
    except Exception as e:  # a clean refusal
        return "%s: %s" % (type(e).__name__, str(e).splitlines()[0] if str(e) else "")
    return None


def child(cases, platform, parser="ov"):
    """Run the cases (a list of [target, seed]) one after another, printing 'start' and 'done' lines."""
    global DESERIALIZE
    DESERIALIZE = parser
    if "libasan" not in os.environ.get("LD_PRELOAD", ""):  # AddressSanitizer reserves terabytes of address space
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    fix = None if all(target == "selftest" for target, _ in cases) else Fixture(platform)
    print("ready", flush=True)
    for target, seed in cases:
        print("start %s %d" % (target, seed), flush=True)
        outcome = run_case(fix, target, seed)
        print("done %s %d %s" % (target, seed, json.dumps(outcome)), flush=True)


def run_batch(cases, timeout, platform="CPU", env=None, parser="ov"):
    """Run cases in one child. Returns (outcomes: {(target, seed): text or None}, failures: [(case, why)])
    where a failure is the case the child was in when it died or hung."""
    cmd = [sys.executable, os.path.abspath(__file__), "--child", json.dumps(cases), "--platform", platform,
           "--parser", parser]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
        out, rc, why = p.stdout, p.returncode, None
        if rc < 0:
            why = "killed by signal %d" % -rc
        elif rc != 0:
            why = "exit status %d: %s" % (rc, p.stderr.strip().splitlines()[-1] if p.stderr.strip() else "")
    except subprocess.TimeoutExpired as e:
        out = e.stdout.decode() if isinstance(e.stdout, bytes) else (e.stdout or "")
        why = "hung (no exit after %g s)" % timeout
    outcomes, current = {}, None
    for line in out.splitlines():
        w = line.split(" ", 3)
        if w[0] == "start":
            current = (w[1], int(w[2]))
        elif w[0] == "done":
            outcomes[(w[1], int(w[2]))] = json.loads(w[3])
            current = None
    failures = []
    if why is not None:
        if current is None and "ready" not in out:
            raise RuntimeError("fuzz: the child failed before its first case: " + why + "\n" +
                               (p.stderr if "p" in locals() else ""))
        failures.append((current, why))
    return outcomes, failures


def fuzz(cases, batch=25, timeout=120, platform="CPU", log=None, parser="ov"):
    """Run every case in batches; a batch that dies is resumed after its culprit, which is re-run alone.

    Returns (outcomes, failures): outcomes maps (target, seed) to None (loaded and stepped) or the exception's
    text; failures lists (case, reason) of the corruptions that crashed or hung, each confirmed alone."""
    outcomes, failures = {}, []
    todo = [list(c) for c in cases]
    while todo:
        chunk, todo = todo[:batch], todo[batch:]
        got, died = run_batch(chunk, timeout, platform, parser=parser)
        outcomes.update(got)
        if died:
            culprit, why = died[0]
            _, alone = run_batch([list(culprit)], timeout, platform, parser=parser)
            failures.append((tuple(culprit), why if alone else why + " (not alone: depends on earlier cases)"))
            if log:
                print("FAILURE %s %d: %s" % (culprit[0], culprit[1], why), file=log, flush=True)
            rest = [c for c in chunk if tuple(c) not in got and tuple(c) != tuple(culprit)]
            todo = rest + todo
    return outcomes, failures


def make_cases(n, seed0=0, targets=TARGETS):
    """n cases spread evenly over targets, seeds from seed0."""
    return [[targets[i % len(targets)], seed0 + i // len(targets)] for i in range(n)]


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", type=int, default=2000, help="corruptions in all (default 2000)")
    parser.add_argument("--seed", type=int, default=1000, help="first seed (default 1000; CI uses 0 upwards)")
    parser.add_argument("--targets", nargs="+", default=list(TARGETS), choices=TARGETS)
    parser.add_argument("--batch", type=int, default=25, help="corruptions per child process")
    parser.add_argument("--timeout", type=float, default=120, help="seconds a child may take before it counts as hung")
    parser.add_argument("--jobs", type=int, default=1, help="children at once")
    parser.add_argument("--platform", default="CPU")
    parser.add_argument("--show", type=int, default=25, help="most frequent refusals to print (default 25)")
    parser.add_argument("--openmm-parser", action="store_true",
                        help="read XML with openmm.XmlSerializer.deserialize alone (default: openmmvesicle.io.deserialize)")
    parser.add_argument("--parser", default="ov", help=argparse.SUPPRESS)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(json.loads(args.child), args.platform, args.parser)
        return
    cases = make_cases(args.cases, args.seed, tuple(args.targets))
    xml_parser = "openmm" if args.openmm_parser else "ov"
    start = time.time()
    if args.jobs > 1:
        from concurrent.futures import ThreadPoolExecutor
        parts = [cases[i::args.jobs] for i in range(args.jobs)]
        with ThreadPoolExecutor(args.jobs) as pool:
            results = list(pool.map(lambda c: fuzz(c, args.batch, args.timeout, args.platform, sys.stdout, xml_parser), parts))
        outcomes = {k: v for r in results for k, v in r[0].items()}
        failures = [f for r in results for f in r[1]]
    else:
        outcomes, failures = fuzz(cases, args.batch, args.timeout, args.platform, sys.stdout, xml_parser)
    print("%d corruptions in %.0f s: %d crashed or hung" % (len(cases), time.time() - start, len(failures)))
    for target in args.targets:
        mine = [v for k, v in outcomes.items() if k[0] == target]
        refused = [v for v in mine if v is not None]
        print("  %-30s %4d run, %4d refused, %4d loaded and stepped" % (target, len(mine), len(refused),
                                                                       len(mine) - len(refused)))
    kinds = {}
    for (target, _), v in outcomes.items():
        if v is not None:
            key = "%-28s %s" % (target, re.sub(r"[-+]?[0-9][0-9.e+-]*", "#", v)[:110])
            kinds[key] = kinds.get(key, 0) + 1
    print("most frequent refusals (target, message with numbers as #):")
    for key, count in sorted(kinds.items(), key=lambda kv: -kv[1])[:args.show]:
        print("  %5d  %s" % (count, key))
    for case, why in failures:
        print("FAILED %s seed %d: %s" % (case[0], case[1], why))
    sys.exit(1 if failures else 0)


if __name__ == "__main__":
    main()
