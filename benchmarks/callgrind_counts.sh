#!/usr/bin/env bash
# Instructions per call of every cell of localsigma-bench-sigma, counted by callgrind (exact and
# repeatable, unlike timings on a shared machine). For each benchmark it runs the binary under
#   valgrind --tool=callgrind --toggle-collect='*LambdaBenchmark*'
# (so only the timed loop is counted, not the set-up or the summary) with a fixed iteration count
# (LOCALSIGMA_BENCH_ITERATIONS: 20 passes over the 1024 configurations) and divides by it. The
# loop itself costs a few instructions per call (overhead/loop). Usage:
#   benchmarks/callgrind_counts.sh build/bench/benchmarks/localsigma-bench-sigma
# LOCALSIGMA_CALLGRIND_MODELS="CtdPlastic CoatOnCopper" restricts it to some rows.
# LOCALSIGMA_CALLGRIND_LEAN=1 counts the lean forms (σ alone, assume_unit, the closed forms;
# rows LOCALSIGMA_CALLGRIND_LEAN_ROWS).
# LOCALSIGMA_CALLGRIND_FUSED=1 counts the fused cells instead (eval_with_sigma<method> against
# eval alone, "fused-*/<model>/<scalar>"); LOCALSIGMA_CALLGRIND_FUSED_ROWS restricts those rows.
set -euo pipefail
bin=${1:?usage: $0 path/to/localsigma-bench-sigma}
command -v valgrind >/dev/null || { echo "callgrind_counts.sh: valgrind not found" >&2; exit 1; }
iters=20480
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

count() {  # count <benchmark name>: instructions per iteration
  local name=$1 out="$tmp/cg.out"
  LOCALSIGMA_BENCH_ITERATIONS=$iters valgrind --tool=callgrind --callgrind-out-file="$out" \
    --toggle-collect='*LambdaBenchmark*' --toggle-collect='*bench_overhead*' \
    "$bin" --benchmark_filter="^${name}(/iterations:[0-9]+)?\$" >"$tmp/run.log" 2>"$tmp/valgrind.log"
  echo $(( $(sed -n 's/^summary: *//p' "$out") / iters ))
}

# table_row WIDTH PAD ROW PREFIX: one table row, the instructions of <PREFIX>eval/<ROW> and, for
# each method, of <PREFIX><method>/<ROW> with its ratio to eval (PAD after the ratio aligns the
# cell with its header); ROW left-aligned in WIDTH characters.
table_row() {
  local width=$1 pad=$2 row=$3 prefix=$4 e s method line
  e=$(count "${prefix}eval/$row")
  line=$(printf "| %-${width}s | %9d |" "$row" "$e")
  for method in analytic dual fd; do
    s=$(count "${prefix}$method/$row")
    line+=$(printf " %6d (%6.2fx)${pad} |" "$s" "$(echo "$s / $e" | bc -l)")
  done
  echo "$line"
}

if [ "${LOCALSIGMA_CALLGRIND_LEAN:-0}" = 1 ]; then
  # the lean forms against eval: fused eval_with_sigma<analytic>, the lean fused call
  # (eval_with_sigma_only<analytic>, assume_unit), σ alone (local_sigma_only) and the lean fused
  # call on the incident slice
  printf '| %-20s | %9s | %-18s | %-18s | %-18s | %-18s |\n' model/scalar "eval Ir" "fused Ir (x)" "lean fused Ir (x)" "sigma alone Ir (x)" "incident Ir (x)"
  printf '|----------------------|----------:|--------------------|--------------------|--------------------|--------------------|\n'
  listed=$("$bin" --benchmark_list_tests)  # the cells that exist (the fused ones only for some rows)
  for row in ${LOCALSIGMA_CALLGRIND_LEAN_ROWS:-Lambert/double Beckmann/double Beckmann/float Ggx/double Ggx/float CtdPlastic/double CtdPlastic/float CoatOnCopper/double CoatOnCopper/float BeckmannNdf/double BeckmannNdf/float Mixture/double Mixture/float AnyBsdf/double AnyBsdf/float RoughDielectric/double RoughDielectric/float}; do
    e=$(count "fused-eval/$row")
    line=$(printf "| %-20s | %9d |" "$row" "$e")
    for cell in fused-analytic lean-fused lean-sigma lean-incident; do
      if [ "$cell" = fused-analytic ] && ! grep -qx "$cell/$row" <<<"$listed"; then line+=$(printf " %-18s |" "-"); continue; fi
      v=$(count "$cell/$row")
      line+=$(printf " %6d (%6.2fx)     |" "$v" "$(echo "$v / $e" | bc -l)")
    done
    echo "$line"
  done
  echo "loop overhead: $(count overhead/loop) instructions per iteration (included above)"
  exit 0
fi

if [ "${LOCALSIGMA_CALLGRIND_FUSED:-0}" = 1 ]; then
  printf '| %-20s | %9s | %-21s | %-21s | %-21s |\n' model/scalar "eval Ir" "fused analytic Ir (x)" "fused dual Ir (x)" "fused fd Ir (x)"
  printf '|----------------------|----------:|-----------------------|-----------------------|-----------------------|\n'
  for row in ${LOCALSIGMA_CALLGRIND_FUSED_ROWS:-Beckmann/double Beckmann/float Ggx/double Ggx/float CtdPlastic/double CtdPlastic/float CoatOnCopper/double CoatOnCopper/float}; do
    table_row 20 '      ' "$row" fused-
  done
  echo "loop overhead: $(count overhead/loop) instructions per iteration (included above)"
  exit 0
fi

printf '| %-13s | %9s | %-16s | %-16s | %-16s |\n' model "eval Ir" "analytic Ir (x)" "dual Ir (x)" "fd Ir (x)"
printf '|---------------|----------:|------------------|------------------|------------------|\n'
for model in ${LOCALSIGMA_CALLGRIND_MODELS:-Lambert Beckmann Ggx BeckmannNdf Mixture AnyBsdf CtdPlastic CoatOnCopper}; do
  table_row 13 '' "$model" ''
done
echo "loop overhead: $(count overhead/loop) instructions per iteration (included above)"
