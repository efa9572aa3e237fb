#!/usr/bin/env bash
# Builds (if needed) and runs every test: GoogleTest and pytest, through ctest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/build.sh
cd "${BUILD_DIR:-build}"
ctest -j2 --output-on-failure --timeout 900
