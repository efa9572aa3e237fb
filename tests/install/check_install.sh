#!/usr/bin/env bash
# Installs the build tree into a fresh prefix and uses it from a clean environment: the package imports
# with only PYTHONPATH set, the plugins are found without any variable, and a Context runs on both platforms.
# Usage: check_install.sh BUILD_DIR [OPENMM_PYTHONPATH]: the second argument is the folder of the Python module openmm
# that the build was made against, when the interpreter does not see it by itself (an OpenMM built from source).
set -euo pipefail
BUILD_DIR=$1
OPENMM_PYTHONPATH=${2:-}
PREFIX=$(mktemp -d)
trap 'rm -rf "$PREFIX"' EXIT
cmake --install "$BUILD_DIR" --prefix "$PREFIX" >/dev/null
cd "$PREFIX"
env -i PATH=/usr/bin:/bin HOME="$PREFIX" PYTHONPATH="$PREFIX/lib/python3/dist-packages${OPENMM_PYTHONPATH:+:$OPENMM_PYTHONPATH}" /usr/bin/python3 - <<'PY'
import openmm, openmmvesicle as ov

v, t = ov.mesh.icosphere(2)
s = openmm.System()
for _ in v:
    s.addParticle(1.0)
f = ov.MembraneForce()
for tri in t:
    f.addTriangle(*tri)
f.setBendingRigidity(20.0)
s.addForce(f)
for name in ("Reference", "CPU"):
    c = openmm.Context(s, openmm.VerletIntegrator(0.001), openmm.Platform.getPlatformByName(name))
    c.setPositions(v)
    print(name, c.getState(getEnergy=True).getPotentialEnergy())
print("installed package:", ov.__file__)
PY
test -f "$PREFIX/include/openmmvesicle/MembraneForce.h"
test -f "$PREFIX/lib/libVesiclePlugin.so"
echo "install check passed"
