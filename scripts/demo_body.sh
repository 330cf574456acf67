#!/usr/bin/env bash
# The localsigma demo: local Beckmann roughness sigma of four materials along theta_h,
# computed by localsigma-probe (docs/probe.md), printed as tables for both slices.
#
#   bash scripts/demo_body.sh [BUILD_DIR]     (default build/demo; scripts/demo.sh builds it)
set -euo pipefail

BUILD=${1:-build/demo}
PROBE="$BUILD/examples/localsigma-probe"
if [ ! -x "$PROBE" ]; then
  echo "demo: $PROBE not found; build with -DLOCALSIGMA_BUILD_EXAMPLES=ON (scripts/demo.sh does)" >&2
  exit 1
fi

NAMES=("gold Beckmann" "GGX" "diffuse+glossy" "Lambert")
MATERIALS=(
  '{"type":"beckmann","alpha":0.1,"fresnel":{"type":"conductor","preset":"gold"}}'
  '{"type":"ggx","alpha":0.2}'
  '{"type":"mix","lobes":[{"weight":0.5,"bsdf":{"type":"lambert"}},{"weight":0.5,"bsdf":{"type":"beckmann","alpha":0.05,"fresnel":{"type":"dielectric","eta":1.5}}}]}'
  '{"type":"lambert"}'
)
THETA_H=(0 2 5 10 20 40)
THETA_D=30
PHI_D=90

QUERIES=()
for th in "${THETA_H[@]}"; do QUERIES+=(--query-angles "$th,0,$THETA_D,$PHI_D"); done

TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT

echo "localsigma demo: local Beckmann roughness sigma (slope measure, analytic jets)"
echo "at theta_d = ${THETA_D} deg, phi_d = ${PHI_D} deg, phi_h = 0, for theta_h = ${THETA_H[*]} deg."
echo
echo "Materials (docs/materials.md):"
for m in "${!NAMES[@]}"; do
  printf '  %-15s %s\n' "${NAMES[$m]}" "${MATERIALS[$m]}"
done

for slice in difference incident; do
  files=()
  for m in "${!MATERIALS[@]}"; do
    f="$TMP/$slice.$m"
    "$PROBE" --material "${MATERIALS[$m]}" --slice "$slice" --global "${QUERIES[@]}" > "$f"
    files+=("$f")
  done
  echo
  if [ "$slice" = difference ]; then
    echo "Slice 'difference' (i and o rotate rigidly with h; theta_d, phi_d fixed):"
  else
    echo "Slice 'incident' (i held, o = reflect(i, h)):"
  fi
  awk -v names="$(IFS='|'; echo "${NAMES[*]}")" -v nfiles="${#files[@]}" '
    function field(line, name,    re, s) {
      re = "\"" name "\":"
      if (!match(line, re "[^,}]*")) return ""
      s = substr(line, RSTART + length(re), RLENGTH - length(re))
      gsub(/"/, "", s)
      return s
    }
    function cell(sigma, status) {
      if (sigma == "" || sigma == "null") return "-"
      return sprintf("%.4f%s", sigma, status == "ok" ? " " : "*")
    }
    FNR == 1 { file++; global[file] = cell(field($0, "global_sigma"), field($0, "status")); next }
    { row = FNR - 1; sig[file, row] = cell(field($0, "sigma"), field($0, "status")); th[row] = field($0, "theta_h_deg"); rows = row }
    END {
      n = split(names, nm, "|")
      printf "  %8s", "theta_h"
      for (m = 1; m <= n; m++) printf " %15s", nm[m]
      printf "\n  %8s", "--------"
      for (m = 1; m <= n; m++) printf " %15s", "---------------"
      printf "\n"
      for (r = 1; r <= rows; r++) {
        printf "  %7.0f\xc2\xb0", th[r]
        for (m = 1; m <= nfiles; m++) printf " %15s", sig[m, r]
        printf "\n"
      }
      printf "  %8s", "global"
      for (m = 1; m <= nfiles; m++) printf " %15s", global[m]
      printf "\n"
    }' "${files[@]}"
done
echo
echo "* = status other than ok (clamped or no local Gaussian; see docs/probe.md)."
echo "global = one Gaussian fitted to the whole lobe at theta_d = 0 (global_sigma)."
echo "At phi_d = 90 deg, i and o are mirror images across the plane the slices tilt h in, so"
echo "both slices have the same first derivative: they differ only at theta_h = 0, where the"
echo "estimator uses second derivatives."
echo "A single query: $PROBE --material '<json>' --query-angles 'theta_h,phi_h,theta_d,phi_d'"

# ---- The example renderer: the ring scene, MLT with local-sigma half-vector perturbations ----
RENDER="$BUILD/examples/renderer/localsigma-render"
if [ -x "$RENDER" ]; then
  OUT="$BUILD/demo_ring_mlt_local"
  echo
  echo "Rendering the 'ring' scene (docs/renderer.md): MLT, half-vector steps from local sigma,"
  echo "256x256, 256 mutations per pixel:"
  echo "  $RENDER --scene ring --integrator mlt --sigma local --mpp 256 --exposure 1 --out $OUT --stats $OUT.json"
  "$RENDER" --scene ring --integrator mlt --sigma local --mpp 256 --exposure 1 --out "$OUT" --stats "$OUT.json"
  awk -F'[:,]' '/"acceptance"|"mutations"|"seconds"|"local_sigma_p50"|"global_sigma"[^_]/ {gsub(/[ "]/, "", $1); gsub(/ /, "", $2); printf "  %-22s %s\n", $1, $2}' "$OUT.json"
  echo "Images: $OUT.exr (linear), $OUT.png (sRGB, exposure +1); statistics: $OUT.json"
fi
