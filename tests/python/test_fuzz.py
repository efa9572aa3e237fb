"""Fuzzing in CI: a few hundred corrupted inputs of every reader, each loaded and stepped in a child
process that must exit normally (scripts/fuzz.py; it runs many more outside CI)."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "scripts"))
import fuzz  # noqa: E402

CASES_PER_TARGET = 30  # 300 corruptions in all: few enough for CI (timing: docs/validation.md)


def test_the_harness_names_a_crash_and_a_hang_and_goes_on():
    # The child that crashes on seed 3 and hangs on seed 5 is reported for exactly those, and the other cases of
    # its batches still run.
    outcomes, failures = fuzz.fuzz([["selftest", s] for s in range(8)], batch=8, timeout=4)
    assert sorted(c[1] for c, _ in failures) == [3, 5]
    reasons = dict((c[1], why) for c, why in failures)
    assert "killed by signal" in reasons[3] and "hung" in reasons[5]  # (SIGABRT under AddressSanitizer)
    assert sorted(k[1] for k in outcomes) == [0, 1, 2, 4, 6, 7]


def test_no_corruption_of_any_reader_crashes_or_hangs():
    cases = fuzz.make_cases(CASES_PER_TARGET * len(fuzz.TARGETS), seed0=0)
    outcomes, failures = fuzz.fuzz(cases, batch=50, timeout=120)
    assert failures == [], failures
    assert len(outcomes) == len(cases)
    for target in fuzz.TARGETS:
        refused = [v for k, v in outcomes.items() if k[0] == target and v is not None]
        # Every target is reached (its readers refuse most of the damage) ...
        assert len(refused) >= CASES_PER_TARGET // 2, (target, len(refused))
    # ... and the plugin's own checkpoints refuse every damaged byte and every cut (their checksum).
    for target in ("membrane_checkpoint", "bundle"):
        mine = [v for k, v in outcomes.items() if k[0] == target]
        assert all(v is not None and ("corrupted" in v or "truncated" in v) for v in mine), (target, mine)
