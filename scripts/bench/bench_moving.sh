#!/usr/bin/env bash
# The moving-obstacle sweep of docs/performance.md: navenv-env-bench on the static safety map
# (datasets/safety.json) and on the safety-dynamic layout with exactly 0, 1 and 3 moving
# obstacles per task (the same tasks otherwise: generated with --moving-min N --moving-max N,
# seed 2023), under the default env config; the four runs alternate for --rounds rounds on one
# CPU. One JSON line per run into OUT.jsonl, then a table of medians and ratios to the static map.
# Usage: scripts/bench/bench_moving.sh [--bin DIR] [--cpu N] [--num-envs N] [--seconds S]
#        [--rounds R] [--out FILE]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/release/bin
cpu=1
num_envs=1
seconds=5
rounds=3
out=/tmp/navenv-bench-moving.jsonl
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin=$2; shift 2 ;;
    --cpu) cpu=$2; shift 2 ;;
    --num-envs) num_envs=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --rounds) rounds=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,8p' "$0"; exit 0 ;;
    *) echo "bench_moving.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
for p in navenv-env-bench navenv-dataset; do
  [ -x "$bin/$p" ] || { echo "bench_moving.sh: $p not found in $bin (cmake --build --preset release)" >&2; exit 1; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for n in 0 1 3; do
  "$bin/navenv-dataset" generate --layout safety-dynamic --seed 2023 --train 700 --val 35 \
    --moving-min $n --moving-max $n -o "$tmp/moving$n.json" > /dev/null
done
: > "$out"
for r in $(seq 1 "$rounds"); do
  for d in datasets/safety.json "$tmp/moving0.json" "$tmp/moving1.json" "$tmp/moving3.json"; do
    echo "== round $r, $(basename "$d") (load average $(cut -d' ' -f1-3 /proc/loadavg))" >&2
    "$bin/navenv-env-bench" --dataset "$d" --num-envs "$num_envs" --seconds "$seconds" --repeats 5 \
      --cpu "$cpu" --json | /usr/bin/python3 -c "import json,sys; j=json.load(sys.stdin); j['round']=$r; j['file']='$(basename "$d")'; print(json.dumps(j))" | tee -a "$out"
  done
done
/usr/bin/python3 - "$out" <<'PY'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1])]
files = list(dict.fromkeys(r["file"] for r in runs))
med = {f: statistics.median(r["steps_per_second"] for r in runs if r["file"] == f) for f in files}
# Same-round ratios to the static map, then their median.
ratio = {f: statistics.median(a["steps_per_second"] / b["steps_per_second"]
                              for a in runs if a["file"] == f
                              for b in runs if b["file"] == files[0] and b["round"] == a["round"])
         for f in files}
print("| dataset | moving per task | steps/s (median) | to the static map (same-round median) |")
print("|---|---|---|---|")
for f in files:
    m = next(r["moving_per_task"] for r in runs if r["file"] == f)
    print(f"| {f} | {m:g} | {med[f]:,.0f} | {ratio[f]:.2f} |")
PY
