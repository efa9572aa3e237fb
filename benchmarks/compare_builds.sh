#!/usr/bin/env bash
# Alternate benchmarks/coupled_step.py between two builds, so that both see the same machine (timings here vary
# by up to 50 % from one run to the next). Usage (from the repository):
#   bash benchmarks/compare_builds.sh NEW_BUILD_DIR OLD_BUILD_DIR [ROUNDS] [DISCOCYTE.npz]
# e.g. bash benchmarks/compare_builds.sh build /tmp/oldbuild 3 vesicle_discocyte_v059.npz
# Each round: 642 vertices on 2 and 1 threads, the discocyte (if given) on 2 threads; then the scaling
# (162, 642, 2562 vertices in a 36^3 box, 2 threads) once per build.
set -euo pipefail
cd "$(dirname "$0")/.."
new=$1; old=$2; rounds=${3:-3}; disc=${4:-}
run() { PYTHONPATH="$1/lib/python3/dist-packages" /usr/bin/python3 benchmarks/coupled_step.py "${@:2}" | tail -n +2; }
for r in $(seq "$rounds"); do
  for b in "$new" "$old"; do
    echo "== $b round $r: 642 vertices, 2 threads"; run "$b" --vertices 642 --threads 2
    echo "== $b round $r: 642 vertices, 1 thread"; run "$b" --vertices 642 --threads 1
    if [ -n "$disc" ]; then echo "== $b round $r: discocyte, 2 threads"; run "$b" --vesicle "$disc" --threads 2; fi
  done
done
for b in "$new" "$old"; do
  echo "== $b: scaling in a 36^3 box, 2 threads"; run "$b" --vertices 162 642 2562 --box 36 36 36 --threads 2 --intervals 20
done
