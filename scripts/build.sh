#!/usr/bin/env bash
# Configures and builds into build/ (or $BUILD_DIR), Release, with -j2 (or $JOBS); NATIVE=1 compiles for this
# machine's processor (-DVESICLE_NATIVE=ON: faster, but the libraries then run only on processors like it).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 \
  -DVESICLE_NATIVE="$([[ ${NATIVE:-0} == 1 ]] && echo ON || echo OFF)" >/dev/null
cmake --build "$BUILD_DIR" -j"${JOBS:-2}"
