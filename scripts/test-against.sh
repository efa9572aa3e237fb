#!/usr/bin/env bash
# Configures, builds and runs every test (ctest) against the OpenMM installed in PREFIX, one built from source say,
# in a build folder of its own: build-openmm-VERSION (or $BUILD_DIR), with -j2 (or $JOBS). A manual check of another
# OpenMM version, not part of CI; docs/openmm-versions.md tells how such an OpenMM is built.
# Usage: scripts/test-against.sh PREFIX
set -euo pipefail
PREFIX=$(realpath "${1:?usage: scripts/test-against.sh OPENMM_PREFIX}")
cd "$(dirname "$0")/.."
# The version as the prefix's Python module states it (the library's file name carries none).
version_py=$(find "$PREFIX" -path '*-packages/openmm/version.py' -print -quit)
version=$([[ -n $version_py ]] && sed -n "s/^short_version = '\(.*\)'$/\1/p" "$version_py" || true)
BUILD_DIR=${BUILD_DIR:-build-openmm-${version:-$(basename "$PREFIX")}}
# The build itself records the prefix (run paths, OpenMM's plugin folder, the tests' PYTHONPATH): nothing in the
# caller's environment may stand in for it.
unset PYTHONPATH OPENMM_PLUGIN_DIR LD_LIBRARY_PATH
echo "test-against: OpenMM ${version:-of unknown version} in $PREFIX, build folder $BUILD_DIR"
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DPython3_EXECUTABLE=/usr/bin/python3 -DOPENMM_DIR="$PREFIX" \
  >/dev/null
cmake --build "$BUILD_DIR" -j"${JOBS:-2}"
cd "$BUILD_DIR"
ctest -j2 --output-on-failure --timeout 900
