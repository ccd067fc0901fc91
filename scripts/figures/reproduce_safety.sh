#!/usr/bin/env bash
# The main job: trains PPO and LPPO on the safety layout's 700 training tasks
# (datasets/safety700.json; each learner with its env server as a child process), evaluates both on
# the 35 validation tasks (the same in safety.json and safety700.json), prints the paper's
# comparison table and draws the learning curves. Usage: scripts/figures/reproduce_safety.sh [BUILD_DIR] [RUNS_DIR]
set -euo pipefail
cd "$(dirname "$0")/../.."
case "${1:-}" in -h|--help) sed -n '2,5p' "$0"; exit 0 ;; esac
build=${1:-build/release}
runs=${2:-runs}
bin=$build/bin
for p in navenv-train navenv-eval; do
  [ -x "$bin/$p" ] || { echo "reproduce_safety.sh: $p not found in $build/bin (cmake --preset release && cmake --build --preset release)" >&2; exit 1; }
done
mkdir -p "$runs"
for algo in ppo lppo; do
  # The main job trains afresh: a run folder from an earlier run.sh is replaced.
  "$bin/navenv-train" --config agent/configs/$algo.json --dataset datasets/safety700.json \
    --out "$runs/$algo-safety" --overwrite
done
/usr/bin/python3 scripts/figures/paper_table.py --build "$build" --dataset datasets/safety.json --split val \
  PPO="$runs/ppo-safety/policy.json" LPPO="$runs/lppo-safety/policy.json"
/usr/bin/python3 scripts/figures/eval_checkpoints.py --build "$build" "$runs/ppo-safety" "$runs/lppo-safety"
/usr/bin/python3 scripts/figures/plot_training.py -o "$runs/curves-safety.png" PPO="$runs/ppo-safety" LPPO="$runs/lppo-safety"
/usr/bin/python3 scripts/figures/seed_table.py --build "$build" PPO="$runs/ppo-safety" LPPO="$runs/lppo-safety"
