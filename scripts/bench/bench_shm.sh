#!/usr/bin/env bash
# The shared-memory server benchmark sweep of docs/performance.md: navenv-shm-bench for group
# sizes 1, 8, 32, 64, 256 and G = 1, 2; one JSON line per run into OUT.jsonl, then a markdown
# table. Usage: scripts/bench/bench_shm.sh [--bin DIR] [--dataset FILE] [--seconds S] [--out FILE]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=build/release/bin
dataset=datasets/safety.json
seconds=6
out=/tmp/navenv-bench-shm.jsonl
while [ $# -gt 0 ]; do
  case "$1" in
    --bin) bin=$2; shift 2 ;;
    --dataset) dataset=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    *) echo "bench_shm.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
: > "$out"
for g in 1 2; do
  for k in 1 8 32 64 256; do
    echo "== group size $k, groups $g (load average $(cut -d' ' -f1-3 /proc/loadavg))" >&2
    "$bin/navenv-shm-bench" --dataset "$dataset" --group-size "$k" --groups "$g" --seconds "$seconds" --json \
      2>/dev/null | tee -a "$out"
  done
done
/usr/bin/python3 - "$out" <<'PY'
import json, sys
rows = [json.loads(l) for l in open(sys.argv[1]) if l.strip()]
print("| G | group size | served steps/s | in-process steps/s | ratio | round trip p50 (us) | p99 (us) "
      "| in-process group step p50 (us) | latency ratio | server CPU share | in-process CPU share | ratio per CPU-second |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|")
def f(v, spec):
    # A figure navenv-shm-bench could not compute (a ratio over a CPU share of 0, on a short phase) is null.
    return "n/a" if v is None else format(v, spec)


for r in rows:
    print(f"| {r['groups']} | {r['group_size']} | {f(r['steps_per_second'], ',.0f')} "
          f"| {f(r['inprocess_steps_per_second'], ',.0f')} | {f(r['ratio'], '.2f')} | {f(r['roundtrip_us_p50'], '.1f')} "
          f"| {f(r['roundtrip_us_p99'], '.0f')} | {f(r['inprocess_group_us_p50'], '.1f')} | {f(r['latency_ratio'], '.2f')} "
          f"| {f(r['server_cpu_share'], '.2f')} | {f(r['inprocess_cpu_share'], '.2f')} | {f(r['ratio_per_cpu_second'], '.2f')} |")
PY
