#!/usr/bin/env bash
# Formats every C++/CUDA source git tracks with .clang-format (clang-format 14, Debian's
# `clang-format`). With --check it changes nothing and exits 1 listing the unformatted files.
set -euo pipefail
cd "$(dirname "$0")/.."

mode=format
[ "${1:-}" = "--check" ] && mode=check

mapfile -t files < <(git ls-files '*.cpp' '*.hpp' '*.h' '*.cu' '*.cuh' '*.cc')
[ "${#files[@]}" -gt 0 ] || exit 0

if [ "$mode" = format ]; then
  clang-format -i --style=file "${files[@]}"
  exit 0
fi

bad=()
for f in "${files[@]}"; do
  if ! clang-format --style=file --dry-run -Werror "$f" >/dev/null 2>&1; then
    bad+=("$f")
  fi
done
if [ "${#bad[@]}" -gt 0 ]; then
  echo "format.sh: ${#bad[@]} file(s) not formatted (run: bash scripts/format.sh):"
  printf '  %s\n' "${bad[@]}"
  exit 1
fi
echo "format.sh: ${#files[@]} files formatted"
