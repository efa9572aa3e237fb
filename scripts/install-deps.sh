#!/usr/bin/env bash
# Installs the Debian 12 packages openmm-vesicle needs to build, test and run (nothing from PyPI).
set -euo pipefail
PACKAGES=(
  cmake g++ make ccache swig
  libopenmm-dev libopenmm-plugins python3-simtk
  libgtest-dev libbenchmark-dev
  python3-dev python3-numpy python3-scipy python3-pytest python3-distributed python3-matplotlib python3-vtk9
)
missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  echo "install-deps: all ${#PACKAGES[@]} packages are installed"
  exit 0
fi
SUDO=""
[[ $(id -u) == 0 ]] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
