#!/usr/bin/env bash
# Builds localsigma with its examples (Release) into build/demo and runs the
# demo (scripts/demo_body.sh).
set -euo pipefail
cd "$(dirname "$0")/.."

bash scripts/install_deps.sh

# shellcheck source=scripts/preset_build.sh
source scripts/preset_build.sh
preset_build demo

if [ -f scripts/demo_body.sh ]; then
  bash scripts/demo_body.sh build/demo
else
  echo "demo: scripts/demo_body.sh not found"
  exit 1
fi
