#!/usr/bin/env bash
# localsigma CI: install dependencies (if missing), check the formatting (.clang-format), then
#   1. build/ci    RelWithDebInfo flags without debug info (-O2, asserts on: no NDEBUG),
#                  -Werror, all tests; the doc tools (no tests) are built by scripts/demo.sh
#   2. build/asan  ASan + UBSan (-O1 -g1: line tables for reports, asserts on), benchmarks off,
#                  all tests except
#                  the label "statistical" (the renderer's convergence tests)
#                  (no -Werror there: GCC's sanitizer instrumentation causes
#                  false-positive warnings; build/ci is the warning gate)
#   3. scripts/fuzz.sh, if it exists
# Exits non-zero on any failure; the last line is a summary.
set -euo pipefail
cd "$(dirname "$0")/.."

start=$(date +%s)
step="install dependencies"
summary_details=""
total_passed=0
total_failed=0

on_exit() {
  rc=$?
  if [ "$rc" -ne 0 ]; then
    echo
    echo "test.sh: FAILED during: ${step} (exit ${rc}) after $(( $(date +%s) - start ))s"
  fi
}
trap on_exit EXIT

bash scripts/install_deps.sh

step="format check (scripts/format.sh --check)"
bash scripts/format.sh --check

JOBS=2
GEN_ARGS=()
if command -v ninja >/dev/null 2>&1; then
  GEN_ARGS=(-G Ninja)
  GEN_NAME="Ninja"
else
  GEN_NAME="Unix Makefiles"
fi

# A build dir configured with another generator cannot be reused.
prepare_build_dir() {
  local dir=$1
  if [ -f "$dir/CMakeCache.txt" ] &&
     ! grep -qx "CMAKE_GENERATOR:INTERNAL=${GEN_NAME}" "$dir/CMakeCache.txt"; then
    echo "test.sh: removing $dir (configured with another generator)"
    rm -rf "$dir"
  fi
}

# run_ctest <name> <build dir> [env...]: runs ctest, adds counts to the totals.
run_ctest() {
  local name=$1 dir=$2
  shift 2
  local log="$dir/ctest.log"
  env "$@" ctest --test-dir "$dir" --output-on-failure -j"$JOBS" \
    --no-tests=error --timeout 900 ${CTEST_EXTRA_ARGS:-} 2>&1 | tee "$log"
  local line total failed
  line=$(grep -E '[0-9]+% tests passed, [0-9]+ tests? failed out of [0-9]+' "$log" | tail -n1 || true)
  total=$(sed -E 's/.* out of ([0-9]+).*/\1/' <<<"$line")
  failed=$(sed -E 's/.* ([0-9]+) tests? failed.*/\1/' <<<"$line")
  total=${total:-0}
  failed=${failed:-0}
  total_passed=$(( total_passed + total - failed ))
  total_failed=$(( total_failed + failed ))
  summary_details+="${name}: $(( total - failed ))/${total} passed; "
}

# ---- 1. RelWithDebInfo + asserts + -Werror ---------------------------------
step="configure build/ci"
prepare_build_dir build/ci
cmake -S . -B build/ci "${GEN_ARGS[@]}" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2" \
  -DLOCALSIGMA_WARNINGS_AS_ERRORS=ON \
  -DLOCALSIGMA_SANITIZE=OFF \
  -DLOCALSIGMA_BUILD_DOC_TOOLS=OFF
step="build build/ci"
cmake --build build/ci -j"$JOBS"
step="ctest build/ci"
run_ctest ci build/ci

# ---- 2. ASan + UBSan ---------------------------------------------------------
step="configure build/asan"
prepare_build_dir build/asan
cmake -S . -B build/asan "${GEN_ARGS[@]}" \
  -DCMAKE_BUILD_TYPE=Debug \
  -DCMAKE_CXX_FLAGS_DEBUG="-O1 -g1" \
  -DLOCALSIGMA_WARNINGS_AS_ERRORS=OFF \
  -DLOCALSIGMA_SANITIZE=ON \
  -DLOCALSIGMA_BUILD_BENCHMARKS=OFF \
  -DLOCALSIGMA_BUILD_DOC_TOOLS=OFF
step="build build/asan"
cmake --build build/asan -j"$JOBS"
step="ctest build/asan"
# The renderer's statistical convergence tests (label "statistical", ~80 s at -O2) run in
# build/ci only: under the sanitizers they would take most of the CI budget; the renderer's
# other tests (closed forms, CLI, determinism) run in both builds.
CTEST_EXTRA_ARGS="-LE statistical" run_ctest asan build/asan \
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1

# ---- 3. Fuzzing (optional hook) ---------------------------------------------
if [ -f scripts/fuzz.sh ]; then
  step="scripts/fuzz.sh"
  bash scripts/fuzz.sh
  summary_details+="fuzz: ok; "
else
  summary_details+="fuzz: skipped (no scripts/fuzz.sh); "
fi

step="done"
echo
echo "test.sh: ${summary_details}$(( $(date +%s) - start ))s"
echo "test.sh: ${total_passed} passed, ${total_failed} failed"
