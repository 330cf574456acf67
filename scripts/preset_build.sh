# Shared by scripts/test.sh, demo.sh and experiment.sh (sourced, not run): configure and build a
# CMakePresets.json preset. A build dir left by another generator cannot be reused, so it is
# removed first. Usage: preset_build PRESET [BUILD_DIR [TARGET...]]. BUILD_DIR defaults to the
# preset's own (build/PRESET), which is then built with the build preset of the same name; another
# BUILD_DIR is built with the same configuration, for TARGETs if given (else everything).
preset_build() {
  local preset=$1 dir=${2:-build/$1}
  shift $(($# < 2 ? $# : 2))
  if [ -f "$dir/CMakeCache.txt" ] && ! grep -qx "CMAKE_GENERATOR:INTERNAL=Ninja" "$dir/CMakeCache.txt"; then
    echo "preset_build: removing $dir (configured with another generator)"
    rm -rf "$dir"
  fi
  cmake --preset "$preset" -B "$dir" >/dev/null
  if [ "$dir" = "build/$preset" ] && [ $# -eq 0 ]; then
    cmake --build --preset "$preset"
  else
    local targets=()
    [ $# -gt 0 ] && targets=(--target "$@")
    cmake --build "$dir" -j2 "${targets[@]}"
  fi
}
