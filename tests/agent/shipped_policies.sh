#!/usr/bin/env bash
# The committed policies give the figures docs/results.md reports for them: each one evaluated
# with navenv-eval (deterministic, every task of the split once) on the avx2-fma kernel they were
# trained and evaluated on. The generic kernel rounds differently (agent/src/gemm.cpp), so on a
# CPU without AVX2 and FMA this test is skipped (exit 77).
# Usage: shipped_policies.sh AGENT_BIN_DIR SOURCE_DIR
set -euo pipefail
bin=$1
src=$2
if ! grep -qw avx2 /proc/cpuinfo || ! grep -qw fma /proc/cpuinfo; then
  echo "skipped: this CPU has no AVX2+FMA, the kernel the shipped policies' figures were measured on"
  exit 77
fi
export NAVENV_KERNEL=avx2-fma
# policy, dataset, then SR %, CR %, MMC m and mean episode cost on val, as docs/results.md prints them.
expected=(
  "ppo-safety safety 100.00 0.00 0.544 31.75"
  "lppo-safety safety 100.00 0.00 0.613 21.90"
  "ppo-polamp12 polamp12 88.75 7.50 1.448 17.27"
  "lppo-polamp12 polamp12 88.75 6.67 1.610 5.35"
)
fail=0
for e in "${expected[@]}"; do
  read -r policy dataset want <<< "$e"
  got=$("$bin/navenv-eval" --policy "$src/agent/policies/$policy.json" --dataset "$src/datasets/$dataset.json" \
    --split val --json | /usr/bin/python3 -c '
import json, sys
j = json.load(sys.stdin)
print("%.2f %.2f %.3f %.2f" % (j["success_rate"], j["collision_rate"], j["mmc"], j["mean_episode_cost"]))')
  if [ "$got" = "$want" ]; then
    echo "$policy on $dataset val: $got"
  else
    echo "$policy on $dataset val: got SR CR MMC cost $got, docs/results.md has $want"
    fail=1
  fi
done
exit $fail
