#!/usr/bin/env bash
# MPCD particle-updates per second of openmm-vesicle (Reference, CPU 1 and 2 threads) and of LAMMPS's
# fix srd (serial and 2 MPI ranks) on the same fluid, in one run: 32^3 cells, n = 10 (327680 particles),
# h = 0.1, kT = 1, random grid shift, cell thermostat. One update = one particle streamed and collided once.
# openmm-vesicle's lines end in /0 for the fluid at rest and /1 for the same fluid in Lees-Edwards shear (the shear
# runs' case, with their stress measurement); LAMMPS's fluid is at rest.
# LAMMPS's fix srd always rotates by 90 degrees about a random axis (no 130-degree option) and uses its own
# rescaling thermostat; its cost per update is comparable, its physics not identical.
# Usage: benchmarks/mpcd_vs_lammps.sh [BUILD_DIR]   (installs Debian's lammps package if it is missing)
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-build}
if ! command -v lmp >/dev/null; then
  SUDO=""; [[ $(id -u) == 0 ]] || SUDO="sudo"
  $SUDO apt-get install -y -q lammps >/dev/null
fi
echo "== openmm-vesicle (uptime: $(uptime | sed 's/.*load average: //'))"
"$BUILD_DIR/bin/MPCDBenchmark" --benchmark_filter=Collision --benchmark_repetitions=3 \
  --benchmark_report_aggregates_only=true 2>&1 | grep -E "^Collision"
echo "== LAMMPS fix srd"
REPS=${REPS:-2} NP_LIST="1 2" bash benchmarks/lammps/run.sh 32 300 | grep -E "^(LAMMPS|case|RESULT|np=)"
