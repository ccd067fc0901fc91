#!/usr/bin/env bash
# navenv-train under mpiexec: one rank gives the plain run's bytes; two ranks (each with its own
# spawned navenv-server) write one run folder with global metrics and a checkpoint that
# navenv-eval reads and that resumes with another number of ranks; nothing is left behind.
# Usage: train.sh BIN_DIR SOURCE_DIR MPIEXEC
set -euo pipefail
bin=$1
src=$2
mpiexec=$3
tmp=$(mktemp -d)
export TMPDIR=$tmp/scratch  # where ranks >= 1 keep their server's files
mkdir -p "$TMPDIR"
trap 'rm -rf "$tmp"' EXIT
run() { "$mpiexec" --oversubscribe --bind-to none "$@"; }
data=$src/datasets/safety.json
cat > "$tmp/tiny.json" <<JSON
{"num_envs": 4, "groups": 2, "rollout_steps": 32, "num_minibatches": 2, "update_epochs": 2,
 "total_steps": 384, "checkpoint_every": 1, "lagrangian": "pid", "update_threads": 2, "env": {}}
JSON
# Columns that do not depend on the machine's speed (kMetricsColumns' timing flag).
cols=1,2,8-25,27

# One rank under mpiexec = the plain run, byte for byte.
"$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/plain" --quiet
run -n 1 "$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/one" --quiet
for f in policy.json checkpoint.json checkpoints/iter_000003.json; do
  cmp "$tmp/plain/$f" "$tmp/one/$f"
done
diff <(cut -d, -f$cols "$tmp/plain/metrics.csv") <(cut -d, -f$cols "$tmp/one/metrics.csv")

# Two ranks: --steps counts the steps of both, so 768 steps are 3 iterations of 2 x 128.
run -n 2 "$bin/navenv-train" --config "$tmp/tiny.json" --spawn-server --dataset "$data" --out "$tmp/two" \
  --steps 768 > "$tmp/two.log"
grep -q "rank 1 of 2" "$tmp/two.log"
grep -q "allreduce of" "$tmp/two.log"
test "$(ls "$tmp/two" | tr '\n' ' ')" = "checkpoint.json checkpoints config.json env_config.json metrics.csv policy.json server.log "
test "$(ls "$tmp/two/checkpoints" | wc -l)" -eq 3
header=$(head -1 "$tmp/two/metrics.csv")
col() { echo "$header" | tr ',' '\n' | grep -nx "$1" | cut -d: -f1; }
test "$(cut -d, -f"$(col env_steps)" "$tmp/two/metrics.csv" | tail -n +2 | tr '\n' ' ')" = "256 512 768 "
test "$(cut -d, -f"$(col world_size)" "$tmp/two/metrics.csv" | tail -n +2 | sort -u)" = 2
grep -q '"world_size":2' "$tmp/two/checkpoint.json"
"$bin/navenv-eval" --policy "$tmp/two/checkpoint.json" --dataset "$data" --split val --json > "$tmp/eval.json"
grep -q '"tasks":35' "$tmp/eval.json"
test "$(ls -A "$TMPDIR")" = ""  # rank 1's server files went with it
# Same seed, same bytes with two ranks too (in-process envs step as the servers do).
run -n 2 "$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/two-b" \
  --steps 768 --quiet > /dev/null
diff <(cut -d, -f$cols "$tmp/two/metrics.csv") <(cut -d, -f$cols "$tmp/two-b/metrics.csv")
# ... and not those of one rank: rank 1 drew its own episodes (its own seed).
if diff -q <(cut -d, -f1,8-15 "$tmp/two/metrics.csv" | sed -n 4p) \
  <(cut -d, -f1,8-15 "$tmp/plain/metrics.csv" | sed -n 4p) > /dev/null; then
  echo "two ranks saw the episodes of one"; exit 1
fi

# Resume the two-rank checkpoint with one rank (the documented rule: the state is global).
"$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/two" \
  --resume "$tmp/two/checkpoint.json" --steps 896 > "$tmp/resume.log"
grep -q "written by 2 rank(s), resuming with 1" "$tmp/resume.log"
test "$(tail -1 "$tmp/two/metrics.csv" | cut -d, -f"$(col env_steps)")" = 896

# --server with several ranks needs a name per rank.
if run -n 2 "$bin/navenv-train" --config "$tmp/tiny.json" --server shared --out "$tmp/srv" --quiet \
  > "$tmp/srv.log" 2>&1; then
  echo "two ranks attached to one server"; exit 1
fi
grep -q "put {rank} in the name" "$tmp/srv.log"
# Ranks started with other settings (mpiexec's app contexts give each its own --config) are
# refused before anything starts, naming the rank and the keys; not a raw MPI error.
sed 's/"update_epochs": 2/"update_epochs": 3, "gamma": 0.9/' "$tmp/tiny.json" > "$tmp/other.json"
if "$mpiexec" --oversubscribe --bind-to none \
  -n 1 "$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/mixed" --quiet : \
  -n 1 "$bin/navenv-train" --config "$tmp/other.json" --in-process --dataset "$data" --out "$tmp/mixed" --quiet \
  > "$tmp/mixed.log" 2>&1; then
  echo "ranks with other settings trained"; exit 1
fi
# Rank 0's message alone names everything: its MPI_Abort may end rank 1 before rank 1 prints.
grep -q "rank 0 of 2: the ranks' settings differ from rank 0's: rank 1 has gamma 0.9 (rank 0: [0-9.]*), update_epochs 3 (rank 0: 2)" "$tmp/mixed.log" \
  || { cat "$tmp/mixed.log"; echo "no message names rank 1, its keys and values"; exit 1; }
if grep -q "MPI_ERR" "$tmp/mixed.log"; then cat "$tmp/mixed.log"; echo "a raw MPI error"; exit 1; fi
test ! -e "$tmp/mixed"  # nothing was written
# --seed differs: refused too (each rank's seed derives from the config's); --cpu may differ.
if "$mpiexec" --oversubscribe --bind-to none \
  -n 1 "$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/mixed" --quiet : \
  -n 1 "$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/mixed" --quiet \
  --seed 5 > "$tmp/mixed.log" 2>&1; then
  echo "ranks with other seeds trained"; exit 1
fi
grep -q "rank 1 has seed" "$tmp/mixed.log" || { cat "$tmp/mixed.log"; exit 1; }
"$mpiexec" --oversubscribe --bind-to none \
  -n 1 "$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/cpus" --quiet \
  --cpu 0 : -n 1 "$bin/navenv-train" --config "$tmp/tiny.json" --in-process --dataset "$data" --out "$tmp/cpus" \
  --quiet --cpu 1 > /dev/null

# The two-rank run's segments are gone (only its own: other tests may be running servers now).
servers=$(sed -n "s/.*navenv server '\([^']*\)'.*/\1/p" "$tmp/two.log" | sort -u)
test "$(echo "$servers" | wc -l)" -eq 2
for s in $servers; do
  if [ -e "/dev/shm/navenv-$s" ]; then echo "segment of $s left behind"; exit 1; fi
done
echo ok
