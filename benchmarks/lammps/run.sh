#!/bin/bash
# Benchmark a pure SRD fluid with LAMMPS fix srd (Debian 12 'lammps' package).
# Usage: ./run.sh [L] [nsteps]      (defaults: L=32 cells/edge, nsteps=300)
# Env:   NC (particles/cell, default 10), NWARM (default 20), NP_LIST (default "1 2"),
#        REPS (repetitions per rank count, default 1; all values printed),
#        TSTAT (fix srd tstat yes|no, default yes),
#        SORT (atom_modify sort period in steps, 1.0 bins; 0 = LAMMPS default; default 0)
set -u
cd "$(dirname "$0")"
L=${1:-32}
NSTEPS=${2:-300}
NC=${NC:-10}
NWARM=${NWARM:-20}
NP_LIST=${NP_LIST:-"1 2"}
REPS=${REPS:-1}
TSTAT=${TSTAT:-yes}
SORT=${SORT:-0}
# first sort happens at step SORT: keep it inside the (untimed) warm-up
if [ "$SORT" -gt 0 ] && [ "$NWARM" -lt "$SORT" ]; then NWARM=$SORT; fi
LMP=${LMP:-lmp}
export OMP_NUM_THREADS=1
LOGDIR=${LOGDIR:-$(mktemp -d)}
mkdir -p "$LOGDIR"

echo "LAMMPS: $($LMP -h | sed -n 's/^Large-scale.* - //p' | head -1)   binary: $(command -v $LMP)"
echo "case: L=$L (cells ${L}^3, a=1), n=$NC/cell, N=$((NC*L*L*L)) particles, h=0.1, kT=1, m=1, timed steps=$NSTEPS (+$NWARM warm-up), tstat=$TSTAT, sort=$SORT"

SUMMARY=""
for NP in $NP_LIST; do
for REP in $(seq 1 $REPS); do
  LOG=$LOGDIR/log.L${L}.n${NC}.s${NSTEPS}.np${NP}.t${TSTAT}.sort${SORT}.r${REP}
  if [ "$NP" -eq 1 ]; then
    CMD=($LMP -in in.srd_pure -var L $L -var nc $NC -var nsteps $NSTEPS -var nwarm $NWARM -var tstat $TSTAT -var sort $SORT -log $LOG -screen none)
  else
    command -v mpirun >/dev/null || { echo "mpirun not found, skipping np=$NP"; continue; }
    CMD=(mpirun --allow-run-as-root -np $NP $LMP -in in.srd_pure -var L $L -var nc $NC -var nsteps $NSTEPS -var nwarm $NWARM -var tstat $TSTAT -var sort $SORT -log $LOG -screen none)
  fi
  echo
  echo "== np=$NP: ${CMD[*]}"
  echo "load before: $(uptime)"
  "${CMD[@]}" || { echo "run failed (np=$NP), see $LOG"; continue; }
  echo "load after:  $(uptime)"
  # thermo output of the timed run (2nd run block in the log)
  awk '/^ *Step /{blk++} blk==2 && /^ *Step /{p=1} p && /^Loop time/{print; exit} p' $LOG
  grep '^CHECK' $LOG
  grep -E '^(Modify|Comm|Neigh|Other|Output) ' $LOG | sed -n '6,10p'
  # Loop time of T on P procs for S steps with N atoms  (2nd occurrence = timed run)
  read T P S N < <(grep '^Loop time of' $LOG | sed -n 2p | awk '{print $4, $6, $9, $12}')
  awk -v t=$T -v p=$P -v s=$S -v n=$N 'BEGIN{
     printf "RESULT np=%d N=%d steps=%d loop_time=%.4f s  updates/s = %.4g  (N*steps/loop_time; collisions done = steps-1, see docs/performance.md)\n", p, n, s, t, n*s/t }'
  echo "$(grep 'CPU use' $LOG | sed -n 2p)"
  SUMMARY+="$(awk -v t=$T -v p=$P -v s=$S -v n=$N -v r=$REP -v ld="$(uptime | sed 's/.*load average: //')" 'BEGIN{printf "np=%d rep=%d loop=%.3fs updates/s=%.4g load_after=[%s]", p, r, t, n*s/t, ld}')"$'\n'
done
done
echo
echo "== summary (L=$L, N=$((NC*L*L*L)), timed steps=$NSTEPS)"
printf "%s" "$SUMMARY"
