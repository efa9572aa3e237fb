#!/bin/bash
# The membrane-viscosity calibration of python/openmmvesicle/data/membrane_viscosity.csv: every run, then the
# analysis that made the CSVs in this folder and the package's table. Each line is resumable (pieces with
# checkpoints in $DIR); run it again to continue, or raise --pieces / add rates and seeds to extend.
# Its measured cost: docs/membrane-viscosity.md, "Cost" (run two of these lines at a time on 2 cores).
#   bash scripts/data/membrane_viscosity/runs.sh [DIR]      (from the repository; default DIR /tmp/calibration)
# The shipped calibration ran these in another order, with 5 pieces instead of 7 for the 0.25-amplitude runs in
# the solvent at rates 0.2, 10 and 30 and for the solvent run at rate 0.2 (the table's notes hold the exact commands).
set -e
DIR=${1:-/tmp/calibration}
export PYTHONPATH=${PYTHONPATH:-build/lib/python3/dist-packages}
PY=/usr/bin/python3
F=scripts/calibrate_membrane_viscosity_forced.py
R=scripts/calibrate_membrane_viscosity.py
OUT=scripts/data/membrane_viscosity
# forced, no solvent: three amplitudes (factor 1 in forced/, 0.5 in linear/, 0.25 in quarter/)
$PY $F --medium none --rates 1 10 100 0.3 3 30 300 0.1 0.2 0.5 --pieces 7 --piece-ps 100 --directory $DIR/forced
$PY $F --medium none --rates 0.1 0.2 0.3 0.5 1 3 10 --pieces 7 --piece-ps 100 --amplitude-factor 0.5 --directory $DIR/linear
$PY $F --medium none --rates 0.1 0.2 0.3 0.5 1 3 10 30 100 --pieces 7 --piece-ps 100 --amplitude-factor 0.25 --directory $DIR/quarter
# forced, in the solvent (driven twice as hard: --velocity 0.3)
$PY $F --medium solvent --velocity 0.3 --rates 0.2 0.3 1 3 10 30 100 --pieces 7 --piece-ps 100 --directory $DIR/forced
$PY $F --medium solvent --velocity 0.3 --rates 1 --pieces 5 --piece-ps 100 --amplitude-factor 0.5 --directory $DIR/linear
$PY $F --medium solvent --velocity 0.3 --rates 0.2 0.3 1 3 10 30 --pieces 7 --piece-ps 100 --amplitude-factor 0.25 --directory $DIR/quarter
# the second size (membrane and solvent drag apart) and the floor's vertex-mass dependence
$PY $F --medium solvent --velocity 0.3 --vertices 1000 --box 28 --rates 10 1 --pieces 5 --piece-ps 100 --directory $DIR/big
$PY $F --medium solvent --velocity 0.3 --vertices 1000 --box 28 --rates 10 --pieces 5 --piece-ps 100 --amplitude-factor 0.25 \
    --directory $DIR/bigquarter
$PY $F --medium none --mass 0.25 --rates 100 --pieces 5 --piece-ps 50 --directory $DIR/mass
# relaxation (Green-Kubo), without and with solvent
$PY $R --rates 0.3 1 3 10 30 100 --steps 80000 --seeds 1 2 3 --equilibrate 10 --max-lag 20 --blocks 3 --flip-interval 20 \
    --pieces $DIR/relax --output $OUT/relaxation_none.csv
$PY $R --medium solvent --rates 3 10 --steps 80000 --seeds 1 2 --equilibrate 10 --max-lag 20 --blocks 3 --flip-interval 20 \
    --pieces $DIR/relax --output $OUT/relaxation_solvent.csv
# analysis
$PY $F --medium none --rates 0.1 0.2 0.3 0.5 1 3 10 30 100 300 --directory $DIR/forced --analyse \
    --amplitudes $DIR/linear $DIR/quarter --output $OUT/forced_none.csv
$PY $F --medium solvent --rates 0.2 0.3 1 3 10 30 100 --directory $DIR/forced --analyse \
    --amplitudes $DIR/linear $DIR/quarter --output $OUT/forced_solvent.csv
$PY $F --medium solvent --rates 1 10 --directory $DIR/forced --analyse --two-sizes $DIR/big
$PY $F --medium solvent --rates 10 --directory $DIR/forced --analyse --amplitudes $DIR/quarter --two-sizes $DIR/big \
    --two-sizes-amplitudes $DIR/bigquarter
$PY $F --medium none --mass 0.25 --rates 100 --directory $DIR/mass --analyse
$PY scripts/make_membrane_viscosity_table.py --relaxation $OUT/relaxation_none.csv $OUT/relaxation_solvent.csv \
    --forced $OUT/forced_none.csv $OUT/forced_solvent.csv --output python/openmmvesicle/data/membrane_viscosity.csv
$PY scripts/plot_membrane_viscosity.py --output docs/membrane_viscosity.png
