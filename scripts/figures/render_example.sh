#!/usr/bin/env bash
# Regenerates docs/img/safety-task0.svg (docs/datasets.md): train task 0 of datasets/safety.json
# with two scripted pure-pursuit drives replayed through the real env.
# Usage: scripts/figures/render_example.sh [BUILD_DIR]   (default build/release)
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-build/release}/bin
for t in navenv-replay navenv-render; do
  [ -x "$bin/$t" ] || { echo "render_example: $bin/$t missing; build it first" >&2; exit 1; }
done
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
ds=datasets/safety.json
/usr/bin/python3 scripts/figures/pursuit_actions.py $ds train 0 2.5 "$tmp/fast.csv" 14,17 18,13 18,4 15,1.2
/usr/bin/python3 scripts/figures/pursuit_actions.py $ds train 0 2.0 "$tmp/centred.csv" 15,17 18.3,15.5 18,12 18,4 15,1
"$bin/navenv-replay" --dataset $ds --split train --task 0 --actions "$tmp/fast.csv" >"$tmp/fast.jsonl"
"$bin/navenv-replay" --dataset $ds --split train --task 0 --actions "$tmp/centred.csv" >"$tmp/centred.jsonl"
for run in fast centred; do
  tail -n 1 "$tmp/$run.jsonl" | /usr/bin/python3 -c "import json, sys; d = json.load(sys.stdin); \
print('$run:', d['outcome'], d['episode_length'], 'steps, episode cost %.2f, min clearance %.3f m' \
% (d['episode_cost'], d['episode_min_clearance']))"
done
mkdir -p docs/img
"$bin/navenv-render" --dataset $ds --split train --task 0 \
  --trajectory "$tmp/fast.jsonl" --label "pursuit 2.5 m/s, cuts corners" \
  --trajectory "$tmp/centred.jsonl" --label "pursuit 2.0 m/s, centred" \
  -o docs/img/safety-task0.svg
