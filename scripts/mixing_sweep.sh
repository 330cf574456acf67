#!/usr/bin/env bash
# The mixing sweep of docs/results.md ("Why local σ lost, and the mixing diagnostics"): equal-time
# MLT renders (HSLT move, indirect light only, 128², 2 threads), every design on every scene and
# seed, the designs interleaved per seed so that machine drift hits them alike; each run writes
# OUT/<scene>_<design>_s<seed>.{exr,png,json} (the JSON is --stats, with the "mixing" object of
# docs/renderer.md §5.10). benchmarks/mixing_table.py turns OUT into the tables.
#
#   scripts/mixing_sweep.sh OUT SECONDS "SCENES" SEED...      (designs from $DESIGNS)
#   DESIGNS="global=--sigma global;local=--sigma local" scripts/mixing_sweep.sh out 8 "ring ctd" 1 2 3 4
#
# A scene is a built-in name or a JSON file (its file name, which must not contain "_", names it).
# LIGHT=full renders all light instead of indirect light only.
# Runs whose JSON exists are skipped, so an interrupted sweep continues where it stopped.
set -euo pipefail
out=$1 seconds=$2 scenes=$3
shift 3
render=${RENDER:-"$(dirname "$0")/../build/experiment/examples/renderer/localsigma-render"}
[ -x "$render" ] || { echo "mixing_sweep.sh: no renderer at $render (cmake --preset experiment && cmake --build build/experiment)" >&2; exit 2; }
: "${DESIGNS:?set DESIGNS to name=flags pairs separated by ;}"
light=(--indirect-only)
[ "${LIGHT:-indirect}" = full ] && light=()
mkdir -p "$out"
IFS=';' read -ra designs <<<"$DESIGNS"
for scene in $scenes; do
    for seed in "$@"; do
        for d in "${designs[@]}"; do
            name=${d%%=*}
            read -ra flags <<<"${d#*=}"
            f="$out/$(basename "$scene")_${name}_s${seed}"
            [ -f "$f.json" ] && continue
            "$render" --scene "$scene" --integrator mlt "${light[@]}" --width 128 --height 128 --time "$seconds" \
                --threads 2 --seed "$seed" "${flags[@]}" --no-progress --stats "$f.json" --out "$f" >/dev/null 2>&1 ||
                echo "mixing_sweep.sh: FAILED $f" >&2
        done
    done
done
