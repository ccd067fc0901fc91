#!/usr/bin/env bash
# Runs every libFuzzer target for SECONDS each (default 20) on a copy of its committed seed
# corpus; fails on any crash and says where the crashing input was saved.
# Usage: scripts/fuzz.sh [SECONDS] [NAME...]   (NAME: env_config for tests/fuzz/fuzz_env_config.cpp)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-20}
[ $# -gt 0 ] && shift
case $seconds in '' | *[!0-9]*) echo "fuzz.sh: SECONDS must be a whole number, not '$seconds'" >&2; exit 2 ;; esac
bash scripts/bootstrap.sh
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz -j "$(nproc)"
bin=build/fuzz/bin
out=build/fuzz/findings
mkdir -p "$out"
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
  for src in tests/fuzz/fuzz_*.cpp; do
    [ -e "$src" ] || continue
    n=${src##*/fuzz_}
    names+=("${n%.cpp}")
  done
fi
[ ${#names[@]} -gt 0 ] || { echo "fuzz.sh: no tests/fuzz/fuzz_*.cpp" >&2; exit 1; }
failed=()
for n in "${names[@]}"; do
  exe=$bin/fuzz_$n
  [ -x "$exe" ] || { echo "fuzz.sh: $exe was not built" >&2; exit 1; }
  seeds=tests/fuzz/corpus/$n
  [ -d "$seeds" ] || { echo "fuzz.sh: no seed corpus $seeds" >&2; exit 1; }
  # The fuzzer adds what it finds to its corpus: a scratch copy keeps the committed one small.
  work=$(mktemp -d "${TMPDIR:-/tmp}/navenv-fuzz-$n.XXXXXX")
  cp -r "$seeds/." "$work/"
  log=$out/$n.log
  echo "fuzz.sh: fuzz_$n for ${seconds} s ($(ls "$seeds" | wc -l) seeds)"
  if "$exe" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$out/$n-" "$work" >"$log" 2>&1; then
    grep -E '^stat::number_of_executed_units|^#[0-9]+.*DONE' "$log" | tail -1 || true
  else
    echo "fuzz.sh: fuzz_$n FAILED; log $log" >&2
    grep -E "^fuzz_$n: |ERROR: |SUMMARY: |Test unit written to|==ERROR" "$log" >&2 || tail -20 "$log" >&2
    failed+=("$n")
  fi
  rm -rf "$work"
done
if [ ${#failed[@]} -gt 0 ]; then
  echo "fuzz.sh: crashes in ${failed[*]}: reproduce with build/fuzz/bin/fuzz_NAME <input>" >&2
  exit 1
fi
echo "fuzz.sh: ${#names[@]} targets, no crash"
