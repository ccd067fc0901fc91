#!/usr/bin/env bash
# The main job on the shipped default dataset: bootstrap, build (release preset), validate the
# datasets, then train PPO and LPPO on datasets/safety700.json (each learner with its env server as
# a child process), evaluate both on the 35 validation tasks and print the paper's comparison table.
# Usage: scripts/run.sh [RUNS_DIR]   (default runs/; 16 M env steps per policy: 1.5 min for PPO and
# 2.1 min for LPPO measured on a quiet 2-core machine with AVX-512, longer when it is shared)
set -euo pipefail
cd "$(dirname "$0")/.."
case "${1:-}" in -h|--help) sed -n '2,6p' "$0"; exit 0 ;; esac
runs=${1:-runs}
bash scripts/bootstrap.sh
cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
bin=build/release/bin
echo "== datasets"
for d in datasets/*.json; do "$bin/navenv-dataset" validate "$d"; done
echo "== training and evaluation (runs in $runs/)"
bash scripts/figures/reproduce_safety.sh build/release "$runs"
