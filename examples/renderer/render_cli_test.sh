#!/usr/bin/env bash
# Command-line tests of localsigma-render: render_cli_test.sh RENDER IMGCOMPARE CASE [MERL_BAKE]
set -uo pipefail
R=$1
C=$2
CASE=$3
BAKE=${4:-}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
fail() { echo "FAIL ($CASE): $*"; exit 1; }
# expect_usage_error ARGS...: the renderer rejects each argument string with exit 2 and a message
expect_usage_error() {
  local args rc
  for args in "$@"; do
    # shellcheck disable=SC2086
    "$R" $args --out "$T/x" >"$T/out" 2>"$T/err"
    rc=$?
    [ "$rc" -eq 2 ] || fail "'$args' exited $rc, expected 2"
    grep -q "localsigma-render:" "$T/err" || fail "'$args' printed no message"
  done
}

case "$CASE" in
help)
  out=$("$R" --help) || fail "--help exited non-zero"
  for flag in --scene --integrator --sigma --spp --mpp --time --threads --seed --indirect-only \
              --large-step --bootstrap --pixel-step --step-scale --s-min --s-max --slice --measure \
              --sigma-method --small-step --caustic-prob --out --exposure --stats --no-progress --write-scene \
              --global-fit --median-probe-paths --export-xml; do
    grep -q -- "$flag" <<<"$out" || fail "--help does not document $flag"
  done
  for mode in local global lobe median; do
    grep -q -- "$mode" <<<"$out" || fail "--help does not list --sigma $mode"
  done
  for scene in ring coated ctd null ring_mesh coated_mesh car; do
    grep -q -- "$scene" <<<"$out" || fail "--help does not list the built-in scene $scene"
  done ;;
export_xml)
  # a JSON scene with a generated mesh exports as XML + OBJ and as a JSON twin; all three render
  # the identical image; an XML scene cannot be exported
  mkdir -p "$T/s"
  cat >"$T/s/g.json" <<'JSON'
{"camera": {"position": [0, 1.5, 2], "look_at": [0, 0.1, 0], "width": 8, "height": 8},
 "materials": {"gold": {"type": "beckmann", "alpha": 0.2, "masking": "separable",
                        "fresnel": {"type": "conductor", "preset": "gold"}},
               "floor": {"type": "lambert", "reflectance": 0.5}},
 "shapes": [
  {"type": "quad", "origin": [-2, 0, 2], "edge_u": [4, 0, 0], "edge_v": [0, 0, -4], "material": "floor"},
  {"type": "mesh", "generate": {"kind": "lathe_ring", "segments": 24, "corner_segments": 2},
   "transform": [{"rotate": {"axis": [0, 1, 0], "angle_deg": 30}}], "material": "gold"},
  {"type": "sphere", "center": [-1, 1.5, 0.5], "radius": 0.25, "emission": 20}]}
JSON
  "$R" --scene "$T/s/g.json" --export-xml "$T/e" 2>"$T/err" || fail "--export-xml: $(cat "$T/err")"
  for f in g.xml g.json g_0.obj; do [ -s "$T/e/$f" ] || fail "--export-xml did not write $f"; done
  grep -q '<shape type="obj"' "$T/e/g.xml" || fail "no obj shape in the XML"
  "$R" --scene "$T/s/g.json" --spp 4 --threads 1 --out "$T/a" --no-progress 2>"$T/err" || fail "scene: $(cat "$T/err")"
  "$R" --scene "$T/e/g.xml" --spp 4 --threads 1 --out "$T/b" --no-progress 2>"$T/err" || fail "xml twin: $(cat "$T/err")"
  "$R" --scene "$T/e/g.json" --spp 4 --threads 1 --out "$T/c" --no-progress 2>"$T/err" || fail "json twin: $(cat "$T/err")"
  cmp -s "$T/a.exr" "$T/b.exr" || fail "the XML twin renders a different image"
  cmp -s "$T/a.exr" "$T/c.exr" || fail "the JSON twin renders a different image"
  "$R" --scene "$T/e/g.xml" --export-xml "$T/f" >"$T/o" 2>"$T/err"
  [ $? -eq 2 ] || fail "exporting an XML scene did not exit 2" ;;
xml_scene)
  # a Mitsuba XML scene (an OBJ mesh relative to it) renders; --write-scene converts it into JSON
  # (mesh path relative to the output) that renders the identical image; an unsupported element
  # exits 2 naming the file and line
  mkdir -p "$T/x" "$T/out"
  printf 'v -1 0 1\nv 1 0 1\nv 1 0 -1\nv -1 0 -1\nvn 0 1 0\nf 1//1 2//1 3//1 4//1\n' >"$T/x/floor.obj"
  cat >"$T/x/s.xml" <<'XML'
<scene version="0.6.0">
  <sensor type="perspective"><float name="fov" value="50"/>
    <transform name="toWorld"><lookat origin="0, 2, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film></sensor>
  <shape type="obj"><string name="filename" value="floor.obj"/>
    <transform name="toWorld"><scale value="2"/></transform>
    <bsdf type="roughconductor"><float name="alpha" value="0.2"/></bsdf></shape>
  <shape type="disk"><transform name="toWorld"><rotate x="1" angle="45"/><translate y="2" z="-2"/></transform>
    <emitter type="area"><rgb name="radiance" value="5, 5, 5"/></emitter></shape>
</scene>
XML
  "$R" --scene "$T/x/s.xml" --spp 4 --threads 1 --out "$T/a" --no-progress 2>"$T/err" || fail "xml scene: $(cat "$T/err")"
  "$R" --scene "$T/x/s.xml" --write-scene "$T/out/s.json" || fail "--write-scene of an xml scene failed"
  grep -q '"file": "../x/floor.obj"' "$T/out/s.json" || fail "the mesh path is not relative to the output: $(cat "$T/out/s.json")"
  "$R" --scene "$T/out/s.json" --spp 4 --threads 1 --out "$T/b" --no-progress 2>"$T/err" || fail "converted scene: $(cat "$T/err")"
  cmp -s "$T/a.exr" "$T/b.exr" || fail "the converted JSON scene renders a different image"
  sed 's/type="disk"/type="cube"/' "$T/x/s.xml" >"$T/x/bad.xml"
  "$R" --scene "$T/x/bad.xml" --out "$T/c" >"$T/o" 2>"$T/err"
  [ $? -eq 2 ] || fail "an unsupported shape did not exit 2"
  grep -q 'bad.xml:8: <shape type="cube">: shape type "cube" is not supported' "$T/err" ||
    fail "the error does not name the file, line and element: $(cat "$T/err")" ;;
mesh_scene)
  # a scene with an OBJ mesh (relative to the scene file) renders with pt and with mlt (HSLT move)
  # (its stats count the walk's re-projections); a missing or malformed OBJ exits 2 naming the file
  # (and the line)
  mkdir -p "$T/m"
  printf 'v -1 0 1\nv 1 0 1\nv 1 0 -1\nv -1 0 -1\nvn 0 1 0\nf 1//1 2//1 3//1 4//1\n' >"$T/m/floor.obj"
  scene='{"camera": {"position": [0, 2, 3], "look_at": [0, 0, 0], "width": 8, "height": 8},
    "materials": {"m": {"type": "beckmann", "alpha": 0.2}},
    "shapes": [{"type": "mesh", "file": "FILE", "transform": [{"scale": 2}], "material": "m"},
               {"type": "disk", "center": [0, 2, -2], "normal": [0, -1, 1], "radius": 0.5, "emission": 5}]}'
  sed 's/FILE/floor.obj/' <<<"$scene" >"$T/m/ok.json"
  for integ in pt mlt; do
    "$R" --scene "$T/m/ok.json" --integrator "$integ" --spp 4 --mpp 16 --bootstrap 1000 --threads 2 \
         --out "$T/$integ" --stats "$T/$integ.json" --no-progress 2>"$T/err" || fail "mesh scene, $integ: $(cat "$T/err")"
  done
  grep -q '"mesh_reprojections"' "$T/mlt.json" || fail "no mesh_reprojections in the mlt stats"
  sed 's/FILE/missing.obj/' <<<"$scene" >"$T/m/missing.json"
  "$R" --scene "$T/m/missing.json" --out "$T/x" >"$T/out" 2>"$T/err"
  [ $? -eq 2 ] || fail "a missing OBJ file did not exit 2"
  grep -q 'missing.obj' "$T/err" || fail "the error does not name the missing file: $(cat "$T/err")"
  printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n' >"$T/m/bad.obj"
  sed 's/FILE/bad.obj/' <<<"$scene" >"$T/m/bad.json"
  "$R" --scene "$T/m/bad.json" --out "$T/x" >"$T/out" 2>"$T/err"
  [ $? -eq 2 ] || fail "a malformed OBJ file did not exit 2"
  grep -q 'bad.obj.*line 4' "$T/err" || fail "the error does not name the file and line: $(cat "$T/err")" ;;
sigma_modes)
  # every --sigma value renders and reports itself; the stats carry the σ used (and the median)
  for mode in local global lobe median; do
    "$R" --scene null --integrator mlt --sigma "$mode" --width 16 --height 16 --mpp 64 --bootstrap 4000 \
         --threads 2 --out "$T/$mode" --stats "$T/$mode.json" --no-progress 2>"$T/err" ||
      fail "--sigma $mode failed: $(cat "$T/err")"
    grep -q "\"sigma\": \"$mode\"" "$T/$mode.json" || fail "--sigma $mode: stats do not say so"
    grep -q '"sigma_p50"' "$T/$mode.json" || fail "--sigma $mode: no sigma_p50 in the stats"
  done
  grep -q '"median_sigma"' "$T/median.json" || fail "--sigma median: no median_sigma in the stats"
  grep -q '"global_fit": "ndf_moment"' "$T/global.json" || fail "default --global-fit is not ndf_moment"
  "$R" --scene null --integrator mlt --sigma global --global-fit least_squares --width 8 --height 8 --mpp 1 \
       --bootstrap 1000 --out "$T/g" --stats "$T/g.json" --no-progress 2>/dev/null || fail "--global-fit least_squares"
  grep -q '"global_fit": "least_squares"' "$T/g.json" || fail "--global-fit least_squares not reported"
  expect_usage_error "--sigma Local" "--sigma lobes" "--sigma" "--global-fit moment" "--median-probe-paths 0" ;;
bad_args)
  expect_usage_error "--integrator bdpt" "--spp -3" "--spp abc" "--spp nan" "--sigma medium" "--small-step bogus" \
                     "--frobnicate" "--time" "--s-min 1 --s-max 0.5" "--step-rule wide" "--shape round" \
                     "--shape covariance" "--step-rule lobe --shape covariance --sigma global" \
                     "--step-rule lobe --hslt-lobes"
  "$R" --step-rule lobe --shape covariance --sigma global --out "$T/x" 2>"$T/err"
  grep -q "needs --sigma local" "$T/err" || fail "no reason for --shape covariance with --sigma global: $(cat "$T/err")" ;;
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
merl_scene)
  # A user MERL file referenced by a path relative to the scene file; a missing one is a scene error.
  [ -x "$BAKE" ] || fail "needs localsigma-merl-bake as 4th argument"
  mkdir -p "$T/s"
  "$BAKE" --material '{"type":"beckmann","alpha":0.1}' --out "$T/s/b.binary" >/dev/null || fail "bake failed"
  cat > "$T/s/scene.json" <<'JSON'
{"camera": {"position": [0, 1.2, 2.5], "look_at": [0, 0, 0], "width": 12, "height": 12},
 "materials": {"m": {"type": "merl", "path": "b.binary"}},
 "shapes": [{"type": "quad", "origin": [-3, 0, 3], "edge_u": [6, 0, 0], "edge_v": [0, 0, -6], "material": "m"},
            {"type": "disk", "center": [0, 2.2, -2.6], "normal": [0, -0.5, 1], "radius": 0.5, "emission": 5}]}
JSON
  (cd "$T" && "$R" --scene s/scene.json --integrator mlt --mpp 4 --bootstrap 2000 --out m --no-progress 2>/dev/null) ||
    fail "scene with a relative MERL path does not render"
  [ -s "$T/m.exr" ] || fail "no image"
  sed -i 's/b.binary/missing.binary/' "$T/s/scene.json"
  (cd "$T" && "$R" --scene s/scene.json --out m2 --no-progress 2>"$T/err"); rc=$?
  [ "$rc" -eq 2 ] || fail "missing MERL file exited $rc"
  grep -q "scene.materials.m.path" "$T/err" || fail "no JSON path: $(cat "$T/err")" ;;
*)
  fail "unknown case" ;;
esac
echo "ok ($CASE)"
