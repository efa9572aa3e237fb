#!/usr/bin/env bash
# From a fresh clone: install the Debian packages, build, install into PREFIX (default ./install) and run the
# main job on a small default: the V* = 0.59 vesicle of examples/paper/data in Lees-Edwards shear (gamma* = 0.5)
# for 0.2 tau, which prints alpha, theta, the solvent particles inside and the wall time per tau, and writes its
# CSV and PNG to PREFIX/example/.   Usage: scripts/setup.sh [PREFIX]
set -euo pipefail
cd "$(dirname "$0")/.."
PREFIX=$(realpath -m "${1:-install}")
bash scripts/install-deps.sh
bash scripts/build.sh
cmake --install "${BUILD_DIR:-build}" --prefix "$PREFIX" >/dev/null
echo "setup: installed into $PREFIX; the Python package is in $PREFIX/lib/python3/dist-packages"
mkdir -p "$PREFIX/example"
PYTHONPATH="$PREFIX/lib/python3/dist-packages" /usr/bin/python3 examples/vesicle_in_shear.py \
  --vesicle examples/paper/data/vesicle_discocyte.npz --shear 0.5 --taus 0.2 --output "$PREFIX/example/shear_0.5"
echo "setup: the run's files are $PREFIX/example/shear_0.5.csv and .png"
