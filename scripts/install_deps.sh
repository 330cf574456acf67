#!/usr/bin/env bash
# Installs localsigma's build/test dependencies from Debian's packages, but
# only when one of them is missing (quiet and fast when all are present).
# Used by scripts/test.sh and scripts/demo.sh.
set -euo pipefail

LOCALSIGMA_PACKAGES=(
  cmake g++ clang libclang-rt-14-dev libglm-dev catch2 libbenchmark-dev
  nlohmann-json3-dev libpng-dev libopenexr-dev libcli11-dev ninja-build clang-format
  libembree-dev libtinyobjloader-dev libpugixml-dev
  pybind11-dev python3-dev python3-numpy python3-pytest python3-matplotlib
)

missing=()
for pkg in "${LOCALSIGMA_PACKAGES[@]}"; do
  status=$(dpkg-query -W -f='${db:Status-Status}' "$pkg" 2>/dev/null || true)
  if [ "$status" != "installed" ]; then
    missing+=("$pkg")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  exit 0
fi

echo "install_deps: installing missing packages: ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "install_deps: done"
