#!/usr/bin/env bash
# The convergence experiment (docs/results.md): MLT with local σ against the three baselines
# --sigma global | lobe | median, run side by side (interleaved) on ring, coated, ctd and the null
# control, with full and indirect-only light.
# Installs the apt dependencies (those of scripts/install_deps.sh plus python3 and
# python3-matplotlib), builds Release into build/experiment and runs
# benchmarks/convergence.py. Options are passed through, e.g.
#   scripts/experiment.sh --quick            (< 10 minutes on 2 cores, build included)
#   scripts/experiment.sh                    (the full run, ≈ 1 h)
#   scripts/experiment.sh --quick --small-step retrace   (the MLT small step; default: the renderer's)
#   scripts/experiment.sh --quick --modes global local   (a subset of the σ modes)
#   scripts/experiment.sh --quick --out build/experiment-out/q2
# Output: build/experiment-out (CSV, plots, summary.md); not committed.
# EXPERIMENT_BUILD_DIR=DIR builds into DIR instead of build/experiment.
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install_deps.sh

missing=()
for pkg in python3 python3-matplotlib; do
  status=$(dpkg-query -W -f='${db:Status-Status}' "$pkg" 2>/dev/null || true)
  [ "$status" = "installed" ] || missing+=("$pkg")
done
if [ "${#missing[@]}" -gt 0 ]; then
  echo "experiment: installing missing packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

BUILD="${EXPERIMENT_BUILD_DIR:-build/experiment}"
GEN_ARGS=()
command -v ninja >/dev/null 2>&1 && GEN_ARGS=(-G Ninja)
if [ -f "$BUILD/CMakeCache.txt" ] && [ "${#GEN_ARGS[@]}" -gt 0 ] &&
   ! grep -qx "CMAKE_GENERATOR:INTERNAL=Ninja" "$BUILD/CMakeCache.txt"; then
  rm -rf "$BUILD"
fi
cmake -S . -B "$BUILD" "${GEN_ARGS[@]}" \
  -DCMAKE_BUILD_TYPE=Release \
  -DLOCALSIGMA_BUILD_EXAMPLES=ON \
  -DLOCALSIGMA_BUILD_TESTS=OFF \
  -DLOCALSIGMA_BUILD_BENCHMARKS=OFF \
  -DLOCALSIGMA_BUILD_DOC_TOOLS=OFF >/dev/null
cmake --build "$BUILD" --target localsigma-render localsigma-imgcompare -j2

# Debian's interpreter (python3-matplotlib lives there), not a pyenv/venv one earlier in PATH.
PY=/usr/bin/python3
[ -x "$PY" ] || PY=python3
exec "$PY" benchmarks/convergence.py --build "$BUILD" "$@"
