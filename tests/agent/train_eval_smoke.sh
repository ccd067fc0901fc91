#!/usr/bin/env bash
# End to end: navenv-train (in-process and, when built, with a spawned navenv-server) on a tiny
# config, the two runs give the same metrics (same seed, same bytes), resume works, and
# navenv-eval reads the policy and prints the metrics JSON.
# Usage: train_eval_smoke.sh AGENT_BIN_DIR SOURCE_DIR
set -euo pipefail
bin=$1
src=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cat > "$tmp/tiny.json" <<JSON
{"num_envs": 4, "groups": 2, "rollout_steps": 32, "num_minibatches": 2, "update_epochs": 2,
 "total_steps": 384, "checkpoint_every": 1, "lagrangian": "pid", "env": {}}
JSON
"$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$src/datasets/safety.json" --out "$tmp/a" --quiet
test "$(wc -l < "$tmp/a/metrics.csv")" -eq 4  # header + 3 iterations
for f in config.json env_config.json checkpoint.json policy.json checkpoints/iter_000003.json; do
  test -s "$tmp/a/$f" || { echo "missing $f"; exit 1; }
done
if [ -x "$bin/navenv-server" ] || [ -x "$bin/../protocol/navenv-server" ]; then
  "$bin/navenv-train" --config "$tmp/tiny.json" --spawn-server --dataset "$src/datasets/safety.json" --out "$tmp/b" --quiet
  # All but the timing columns (wall time, steps/s, rollout/update seconds, update samples/s).
  cols=1,2,8-25
  diff <(cut -d, -f$cols "$tmp/a/metrics.csv") <(cut -d, -f$cols "$tmp/b/metrics.csv")
fi
"$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$src/datasets/safety.json" --out "$tmp/a" \
  --steps 512 --resume "$tmp/a/checkpoint.json" --quiet
test "$(wc -l < "$tmp/a/metrics.csv")" -eq 5  # one more iteration appended
"$bin/navenv-eval" --policy "$tmp/a/policy.json" --dataset "$src/datasets/safety.json" --split val --json > "$tmp/eval.json"
for k in '"tasks":35' '"success_rate"' '"collision_rate"' '"timeout_rate"' '"mmc"' '"mean_episode_cost"' '"per_task"'; do
  grep -q "$k" "$tmp/eval.json" || { echo "eval JSON lacks $k"; cat "$tmp/eval.json"; exit 1; }
done
# Bad input names the field.
echo '{"gama": 0.9}' > "$tmp/bad.json"
if "$bin/navenv-train" --config "$tmp/bad.json" --in-process --dataset "$src/datasets/safety.json" --out "$tmp/c" 2> "$tmp/err"; then
  echo "bad config accepted"; exit 1
fi
grep -q "gama: unknown key" "$tmp/err"
echo ok
