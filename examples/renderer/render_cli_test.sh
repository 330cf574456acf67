#!/usr/bin/env bash
# Command-line tests of localsigma-render: render_cli_test.sh RENDER IMGCOMPARE CASE
set -uo pipefail
R=$1
C=$2
CASE=$3
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL ($CASE): $*"; exit 1; }

case "$CASE" in
help)
  out=$("$R" --help) || fail "--help exited non-zero"
  for flag in --scene --integrator --sigma --spp --mpp --time --threads --seed --indirect-only \
              --large-step --bootstrap --pixel-step --step-scale --s-min --s-max --slice --measure \
              --sigma-method --out --exposure --stats --no-progress --write-scene; do
    grep -q -- "$flag" <<<"$out" || fail "--help does not document $flag"
  done ;;
bad_args)
  for args in "--integrator bdpt" "--spp -3" "--spp abc" "--sigma medium" "--frobnicate" "--time" \
              "--s-min 1 --s-max 0.5"; do
    # shellcheck disable=SC2086
    "$R" $args --out "$T/x" >"$T/out" 2>"$T/err"
    rc=$?
    [ "$rc" -eq 2 ] || fail "'$args' exited $rc, expected 2"
    grep -q "localsigma-render:" "$T/err" || fail "'$args' printed no message"
  done ;;
bad_scene)
  printf '{"camera": {"position": [0,0,1], "look_at": [0,0,0]}, "materials": {"m": {"type": "beckmann", "alpha": -2}}, "shapes": []}' > "$T/s.json"
  "$R" --scene "$T/s.json" --out "$T/x" 2>"$T/err"; rc=$?
  [ "$rc" -eq 2 ] || fail "bad scene exited $rc"
  grep -q "scene.materials.m.alpha" "$T/err" || fail "no JSON path in: $(cat "$T/err")"
  printf '{"camera": ' > "$T/t.json"
  "$R" --scene "$T/t.json" --out "$T/x" 2>"$T/err"; rc=$?
  [ "$rc" -eq 2 ] || fail "truncated scene exited $rc"
  grep -q "not valid JSON" "$T/err" || fail "truncated scene: $(cat "$T/err")"
  "$R" --scene nosuchscene --out "$T/x" 2>"$T/err"; rc=$?
  [ "$rc" -eq 2 ] || fail "missing scene exited $rc" ;;
outputs_and_determinism)
  # Same seed and thread count → bit-identical EXR; the stats JSON has the documented keys.
  for k in 1 2; do
    "$R" --scene null --integrator mlt --width 24 --height 24 --mpp 16 --bootstrap 5000 --threads 2 \
         --seed 5 --out "$T/m$k" --stats "$T/s$k.json" --no-progress 2>/dev/null || fail "render $k failed"
  done
  [ -s "$T/m1.exr" ] && [ -s "$T/m1.png" ] || fail "no EXR/PNG written"
  cmp -s "$T/m1.exr" "$T/m2.exr" || fail "two runs with the same seed differ"
  for key in mutations acceptance small_acceptance normalisation materials mutations_per_second_per_thread; do
    grep -q "\"$key\"" "$T/s1.json" || fail "stats JSON lacks $key"
  done
  "$C" "$T/m1.exr" "$T/m2.exr" --json | grep -q '"mean_delta_e":0,' || fail "identical renders compare non-zero"
  "$R" --scene null --integrator mlt --width 24 --height 24 --mpp 16 --bootstrap 5000 --threads 2 \
       --seed 6 --out "$T/m3" --no-progress 2>/dev/null || fail "render 3 failed"
  cmp -s "$T/m1.exr" "$T/m3.exr" && fail "different seeds gave identical images"
  true ;;
interrupt)
  # SIGINT stops a long render, which still writes its images.
  "$R" --scene null --integrator pt --width 32 --height 32 --spp 1000000 --threads 2 --out "$T/i" --no-progress 2>"$T/err" &
  pid=$!
  sleep 3
  kill -INT "$pid"
  wait "$pid"; rc=$?
  [ "$rc" -eq 0 ] || fail "interrupted render exited $rc: $(cat "$T/err")"
  grep -q "interrupted" "$T/err" || fail "no 'interrupted' note: $(cat "$T/err")"
  [ -s "$T/i.exr" ] || fail "no EXR after Ctrl-C" ;;
write_scene)
  "$R" --scene ring --write-scene "$T/ring.json" || fail "--write-scene failed"
  "$R" --scene "$T/ring.json" --width 8 --height 8 --spp 1 --out "$T/w" --no-progress 2>/dev/null || fail "written scene does not render" ;;
*)
  fail "unknown case" ;;
esac
echo "ok ($CASE)"
