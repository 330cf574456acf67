#!/usr/bin/env bash
# localsigma CI: install dependencies (if missing), check the formatting (.clang-format), then
# build, test with the CMakePresets.json presets
#   1. ci    build/ci: RelWithDebInfo flags without debug info (-O2, asserts on: no NDEBUG; the
#            unit tests of tests/ at -O1, tests/CMakeLists.txt), -Werror, all tests, the Python
#            module for /usr/bin/python3 (LOCALSIGMA_BUILD_PYTHON)
#            and its pytest suite (label "python"); the doc tools (no tests) are built by
#            scripts/demo.sh
#   2. asan  build/asan: ASan + UBSan (-O0 -g1: line tables for reports, asserts on; the tests
#            that run longest are compiled at -O1, see tests/CMakeLists.txt), benchmarks
#            off, all tests except the float-against-double and σ-alone identities (not built
#            there, tests/CMakeLists.txt) and the labels "statistical" (the renderer's convergence tests),
#            "packaging" and "consumer" (compile-time and CMake checks that build nothing with the
#            sanitizers: their verdicts are those of build/ci) (no -Werror there: GCC's sanitizer
#            instrumentation causes false-positive warnings; build/ci is the warning gate); the
#            Python module is not built there (docs/python.md, "Tests" says why)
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

# shellcheck source=scripts/preset_build.sh
source scripts/preset_build.sh

# run_ctest <name> <build dir>: runs the test preset <name> (CMakePresets.json) on that build
# dir and adds the counts to the totals.
run_ctest() {
  local name=$1 dir=$2
  local log="$dir/ctest.log"
  ctest --preset "$name" --test-dir "$dir" 2>&1 | tee "$log"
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

# ---- 1. preset "ci": RelWithDebInfo flags (-O2, asserts on), -Werror ----------
step="configure and build build/ci (preset ci)"
preset_build ci
step="ctest build/ci"
run_ctest ci build/ci

# ---- 2. preset "asan": ASan + UBSan ------------------------------------------
step="configure and build build/asan (preset asan)"
preset_build asan
step="ctest build/asan"
# The renderer's statistical convergence tests (label "statistical") run in build/ci only: under
# the sanitizers they would take most of the CI budget; the renderer's other tests (closed forms,
# CLI, determinism) run in both builds. So do the header, layering and consumer checks (labels
# "packaging", "consumer"): they compile with their own flags, not the sanitizers'. The test
# preset "asan" excludes the three labels and sets ASAN_OPTIONS/UBSAN_OPTIONS.
run_ctest asan build/asan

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
