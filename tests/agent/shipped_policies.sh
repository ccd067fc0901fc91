#!/usr/bin/env bash
# The committed policies give the figures docs/results.md reports for them: each one evaluated
# with navenv-eval (deterministic, every task of the split once) on the avx2-fma kernel, and again
# on avx512 where the CPU has it (it gives avx2-fma's bytes; the polamp12 policies were trained on
# avx2-fma, the safety ones on avx512).
# The generic kernel rounds differently (agent/src/gemm.cpp), so on a CPU without AVX2 and FMA
# this test is skipped (exit 77).
# With SHARED_DIR (the agent.shipped_policies.ref test) it checks instead the polamp12 policies on
# the reference's own tasks, ../shared/polamp/maps read through the importer (1,200 tasks that no
# policy was trained or picked on; docs/results.md, "On POLAMP's own tasks"), and the reference
# profile's safety policies on ../shared/polamp/safety (its 70 tasks; docs/results.md, "The paper's
# table on the reference's terms").
# Usage: shipped_policies.sh AGENT_BIN_DIR SOURCE_DIR [SHARED_DIR]
set -euo pipefail
bin=$1
src=$2
shared=${3:-}
if ! grep -qw avx2 /proc/cpuinfo || ! grep -qw fma /proc/cpuinfo; then
  echo "skipped: this CPU has no AVX2+FMA, the kernel the shipped policies' figures were measured on"
  exit 77
fi
kernels=(avx2-fma)
if grep -qw avx512f /proc/cpuinfo && grep -qw avx512vl /proc/cpuinfo &&
  grep -qw avx512dq /proc/cpuinfo && grep -qw avx512bw /proc/cpuinfo; then
  kernels+=(avx512)
fi
# policy, dataset, then SR %, CR %, MMC m and mean episode cost on the split, as docs/results.md
# prints them.
split=val
datasets=$src/datasets
expected=(
  "ppo-safety safety 97.14 2.86 0.477 39.92"
  "lppo-safety safety 100.00 0.00 0.581 19.52"
  "ppo-safety-torch safety 100.00 0.00 0.456 39.60"
  "ppo-polamp12 polamp12 91.25 5.00 1.442 17.97"
  "lppo-polamp12 polamp12 91.25 4.58 1.603 5.59"
  "ppo-safety-polamp safety 100.00 0.00 1.709 59.92"
  "lppo-safety-polamp safety 100.00 0.00 1.848 22.54"
  "ppo-safety-dynamic safety-dynamic 85.71 14.29 0.626 12.09"
  "lppo-safety-dynamic safety-dynamic 68.57 17.14 0.590 5.87"
)
if [ -n "$shared" ]; then
  datasets=$(mktemp -d)
  trap 'rm -rf "$datasets"' EXIT
  "$bin/navenv-dataset" import-polamp "$shared/polamp/maps" -o "$datasets/ref-maps.json" > /dev/null
  "$bin/navenv-dataset" import-polamp "$shared/polamp/safety" -o "$datasets/ref-safety.json" > /dev/null
  split=train
  expected=(
    "ppo-polamp12 ref-maps 99.75 0.17 2.188 1.33"
    "lppo-polamp12 ref-maps 99.50 0.50 2.269 0.43"
    "ppo-safety-polamp ref-safety 100.00 0.00 1.705 63.53"
    "lppo-safety-polamp ref-safety 100.00 0.00 1.832 21.23"
  )
fi
fail=0
for kernel in "${kernels[@]}"; do
  for e in "${expected[@]}"; do
    read -r policy dataset want <<< "$e"
    got=$(NAVENV_KERNEL=$kernel "$bin/navenv-eval" --policy "$src/agent/policies/$policy.json" \
      --dataset "$datasets/$dataset.json" --split $split --json | /usr/bin/python3 -c '
import json, sys
j = json.load(sys.stdin)
print("%.2f %.2f %.3f %.2f" % (j["success_rate"], j["collision_rate"], j["mmc"], j["mean_episode_cost"]))')
    if [ "$got" = "$want" ]; then
      echo "$policy on $dataset $split ($kernel): $got"
    else
      echo "$policy on $dataset $split ($kernel): got SR CR MMC cost $got, docs/results.md has $want"
      fail=1
    fi
  done
done
exit $fail
