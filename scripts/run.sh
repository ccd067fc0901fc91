#!/usr/bin/env bash
# The main job on the shipped default dataset: bootstrap, build, check the datasets, and run the
# env benchmark. Usage: scripts/run.sh [--dataset FILE] [--seconds S]
set -euo pipefail
cd "$(dirname "$0")/.."
dataset=datasets/safety.json
seconds=5
while [ $# -gt 0 ]; do
  case "$1" in
    --dataset) dataset=$2; shift 2 ;;
    --seconds) seconds=$2; shift 2 ;;
    -h|--help) sed -n '2,3p' "$0"; exit 0 ;;
    *) echo "run.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
bash scripts/bootstrap.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
bin=build/release/bin
echo "== datasets"
for d in datasets/*.json; do "$bin/navenv-dataset" validate "$d"; done
echo "== env benchmark ($dataset, one core)"
for n in 1 64; do "$bin/navenv-bench" env --dataset "$dataset" --num-envs "$n" --seconds "$seconds"; done
