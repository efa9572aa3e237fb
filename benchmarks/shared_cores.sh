#!/usr/bin/env bash
# The coupled step when the cores are shared (benchmarks/coupled_step.py, 642 vertices, 2 threads, 20 intervals).
# Usage (from the repository):
#   bash benchmarks/shared_cores.sh [BUILD_DIR] [ROUNDS] [OTHER_BUILD_DIR] [BUSY]
# With BUSY = 0 (the default), each round runs two copies at once (BUILD_DIR's and OTHER_BUILD_DIR's, which
# defaults to BUILD_DIR), as when a user starts two simulations side by side on a 2-core machine. With BUSY = k > 0,
# k busy single-threaded processes run for the whole benchmark (as a soak or a sweep's one-thread runs would),
# and each round runs BUILD_DIR's copy, then OTHER_BUILD_DIR's. Each run prints its solvent-only and coupled times
# per collision interval.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}; rounds=${2:-3}; other=${3:-$build}; busy=${4:-0}
run() {
  PYTHONPATH="$1/lib/python3/dist-packages" /usr/bin/python3 benchmarks/coupled_step.py --vertices 642 --threads 2 \
    --intervals 20 | awk -v b="$1" '/solvent only/ {s = $3} /vertices:/ {c = $3} END {print b ": solvent only " s " ms, coupled " c " ms per interval"}'
}
spinners=()
cleanup() { for p in "${spinners[@]}"; do kill "$p" 2>/dev/null || true; done; rm -f /tmp/shared_cores.$$.*; }
trap cleanup EXIT
for k in $(seq "$busy"); do
  /usr/bin/python3 -c "while True: pass" &
  spinners+=($!)
done
for r in $(seq "$rounds"); do
  echo "== round $r"
  if [ "$busy" -gt 0 ]; then
    run "$build"
    run "$other"
  else
    run "$build" > /tmp/shared_cores.$$.a &
    run "$other" > /tmp/shared_cores.$$.b &
    wait
    cat /tmp/shared_cores.$$.a /tmp/shared_cores.$$.b
  fi
done
