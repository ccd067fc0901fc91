#!/usr/bin/env bash
# End to end: navenv-train (in-process and, when built, with a spawned navenv-server) on a tiny
# config, the two runs give the same metrics (same seed, same bytes), resume works, and
# navenv-eval reads the policy and prints the metrics JSON (with per-map figures).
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
if [ -x "$bin/navenv-server" ]; then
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
# The per-map figures of a dataset of twelve maps add up to the split's.
"$bin/navenv-eval" --policy "$tmp/a/policy.json" --dataset "$src/datasets/polamp12.json" --json > "$tmp/eval12.json"
/usr/bin/python3 - "$tmp/eval12.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
pm = j["per_map"]
assert [m["map"] for m in pm] == list(range(12)), pm
assert sum(m["tasks"] for m in pm) == j["tasks"] == 240
for key in ("success_rate", "collision_rate", "timeout_rate", "mean_episode_cost"):
    total = sum(m[key] * m["tasks"] for m in pm) / j["tasks"]
    assert abs(total - j[key]) < 1e-9, (key, total, j[key])
for m in pm:
    tasks = [t for t in j["per_task"] if t["map"] == m["map"]]
    assert len(tasks) == m["tasks"]
    assert sum(t["outcome"] == "success" for t in tasks) == round(m["success_rate"] * m["tasks"] / 100)
PY
if [ -x "$bin/navenv-server" ]; then
  # Against a server running val in order (6 envs: tasks wrap unevenly over the envs), navenv-eval
  # gives the same results as in-process, from "tasks" on.
  name=eval-smoke-$$
  "$bin/navenv-server" --name "$name" --dataset "$src/datasets/safety.json" --split val --order ordered \
    --num-envs 6 --groups 2 2> "$tmp/server.log" &
  server_pid=$!
  trap 'kill $server_pid 2>/dev/null || true; rm -rf "$tmp"' EXIT
  "$bin/navenv-eval" --policy "$tmp/a/policy.json" --server "$name" --dataset "$src/datasets/safety.json" --json \
    > "$tmp/eval-server.json"
  diff <(sed -E 's/.*("tasks":)/\1/' "$tmp/eval.json") <(sed -E 's/.*("tasks":)/\1/' "$tmp/eval-server.json")
  # The wrong split, the wrong dataset, and training on a val server are refused, naming the cause.
  if "$bin/navenv-eval" --policy "$tmp/a/policy.json" --server "$name" --split train 2> "$tmp/err"; then
    echo "eval on a val server accepted --split train"; exit 1
  fi
  grep -q "serves the val split but --split is train" "$tmp/err"
  if "$bin/navenv-eval" --policy "$tmp/a/policy.json" --server "$name" --dataset "$src/datasets/polamp12.json" \
    2> "$tmp/err"; then
    echo "eval accepted a dataset the server does not serve"; exit 1
  fi
  grep -q "has hash" "$tmp/err"
  if "$bin/navenv-train" --config "$tmp/tiny.json" --server "$name" --out "$tmp/d" --quiet 2> "$tmp/err"; then
    echo "train accepted a val server"; exit 1
  fi
  grep -q "serves the val split; training draws from train" "$tmp/err"
  kill "$server_pid"
  wait "$server_pid" || true
fi
# Picking on a split of its own: eval_checkpoints.py writes the curve under --curve, every 2nd
# checkpoint; seed_table.py --pick best evaluates the curve's best checkpoint (the earliest of
# equals) and weights the training collision rate by each iteration's episodes.
"$src/scripts/figures/eval_checkpoints.py" --build "$bin/.." --dataset "$src/datasets/safety.json" --curve tune_curve.csv \
  --every 2 "$tmp/a" > /dev/null
"$src/scripts/figures/seed_table.py" --build "$bin/.." --dataset "$src/datasets/safety.json" --curve tune_curve.csv \
  --pick best --json A="$tmp/a" > "$tmp/seeds.json"
/usr/bin/python3 - "$tmp/a" "$tmp/seeds.json" <<'PY'
import csv, json, sys
run, rows = sys.argv[1], json.load(open(sys.argv[2]))
curve = list(csv.DictReader(open(f"{run}/tune_curve.csv")))
assert [int(c["iteration"]) for c in curve] == [2, 4], curve
best = max(curve, key=lambda c: (float(c["success_rate"]), -int(c["iteration"])))
(r,) = rows
assert r["picked"]["iteration"] == int(best["iteration"]), (r["picked"], best)
assert r["policy"].endswith(f"checkpoints/iter_{int(best['iteration']):06d}.json"), r["policy"]
assert abs(r["success_rate"] - float(best["success_rate"])) < 1e-9  # same checkpoint, same split
m = list(csv.DictReader(open(f"{run}/metrics.csv")))
eps = sum(int(x["episodes"]) for x in m)
cr = sum(float(x["collision_rate"]) * int(x["episodes"]) for x in m if int(x["episodes"])) / eps
assert eps > 0 and cr == cr, (eps, cr)
assert abs(r["train_collision_all"] - cr) < 1e-9, (r["train_collision_all"], cr)
PY
# A wall-time budget that no checkpoint falls in is refused, naming the curve.
if "$src/scripts/figures/seed_table.py" --build "$bin/.." --dataset "$src/datasets/safety.json" --curve tune_curve.csv \
  --pick best --minutes 1e-9 A="$tmp/a" > /dev/null 2> "$tmp/err"; then
  echo "seed_table.py accepted a budget without checkpoints"; exit 1
fi
grep -q "tune_curve.csv: no checkpoint within the first 1e-09 minutes" "$tmp/err"
# Bad input names the field.
echo '{"gama": 0.9}' > "$tmp/bad.json"
if "$bin/navenv-train" --config "$tmp/bad.json" --in-process --dataset "$src/datasets/safety.json" --out "$tmp/c" 2> "$tmp/err"; then
  echo "bad config accepted"; exit 1
fi
grep -q "gama: unknown key" "$tmp/err"
echo ok
