#!/usr/bin/env bash
# From a fresh clone: install the Debian packages, build, install into PREFIX (default ./install) and run
# the main example on a small default.   Usage: scripts/setup.sh [PREFIX]
set -euo pipefail
cd "$(dirname "$0")/.."
PREFIX=$(realpath -m "${1:-install}")
bash scripts/install-deps.sh
bash scripts/build.sh
cmake --install "${BUILD_DIR:-build}" --prefix "$PREFIX" >/dev/null
echo "setup: installed into $PREFIX; the Python package is in $PREFIX/lib/python3/dist-packages"
PYTHONPATH="$PREFIX/lib/python3/dist-packages" /usr/bin/python3 examples/vesicle_relaxation.py
