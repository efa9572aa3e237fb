#!/usr/bin/env bash
# What the vertex mass and the MD step would buy: for each vertex mass (amu; the solvent's is 1) and number of MD
# steps per collision interval (h = 0.1 ps), the coupled step's time and its ratio to the solvent alone
# (benchmarks/coupled_step.py: the 642-vertex sphere in the 36 x 16 x 24 nm box, gamma* = 0.5, thermostat) and how
# well the integrator keeps a vesicle's energy without solvent over the same 10 ps
# (benchmarks/energy_conservation.py, default step energy tolerance). The defaults are mass 1 and 20 steps
# (dt = h/20, docs/model.md section 1); any other choice changes the model and needs its observables checked again.
# Usage: benchmarks/vertex_mass_scan.sh [BUILD_DIR] [MASSES] [STEPS]   e.g. build "1 4 25" "20 10 5"
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-build}
MASSES=${2:-1 4 10 25 100}
STEPS=${3:-20 10 5 4 2}
THREADS=${THREADS:-2}
export PYTHONPATH="$BUILD_DIR/lib/python3/dist-packages"
PY=/usr/bin/python3
printf "%6s %6s %10s %12s %12s %7s %10s %14s\n" mass steps dt_ps solvent_ms coupled_ms ratio halvings "max|dE|_kJ/mol"
for m in $MASSES; do
  for s in $STEPS; do
    dt=$($PY -c "print(0.1 / $s)")
    # A step too long for the mass fails (the integrator cannot keep the energy): "-" in the table.
    out=$($PY benchmarks/coupled_step.py --mass "$m" --steps "$s" --threads "$THREADS" --intervals 30 2>/dev/null || true)
    solvent=$(echo "$out" | sed -n 's/^solvent only: \([0-9.]*\) ms.*/\1/p')
    coupled=$(echo "$out" | sed -n 's/.*vertices: \([0-9.]*\) ms.*/\1/p')
    ratio=$(echo "$out" | sed -n 's/.*ratio \([0-9.]*\),.*/\1/p')
    halvings=$(echo "$out" | sed -n 's/.*, \([0-9.]*\) halvings.*/\1/p')
    energy=$($PY benchmarks/energy_conservation.py --vertices 642 --tolerance 0 --mass "$m" --dt "$dt" --time 10 \
             2>/dev/null | sed -n 's/.*max |E - E0| \([0-9.e+-]*\) kJ.*/\1/p' || true)
    printf "%6s %6s %10s %12s %12s %7s %10s %14s\n" "$m" "$s" "$dt" "${solvent:--}" "${coupled:--}" "${ratio:--}" \
      "${halvings:--}" "${energy:--}"
  done
done
