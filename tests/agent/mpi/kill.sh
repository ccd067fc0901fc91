#!/usr/bin/env bash
# Killing one rank of a two-rank navenv-train ends the whole run within seconds, naming the
# rank, and leaves no navenv-server child and no shared-memory segment behind.
# Usage: kill.sh BIN_DIR SOURCE_DIR MPIEXEC
set -euo pipefail
bin=$1
src=$2
mpiexec=$3
tmp=$(mktemp -d)
export TMPDIR=$tmp/scratch
mkdir -p "$TMPDIR"
job=
trap '[ -n "$job" ] && kill -9 "$job" 2>/dev/null; rm -rf "$tmp"' EXIT
cat > "$tmp/cfg.json" <<JSON
{"num_envs": 8, "groups": 2, "rollout_steps": 64, "num_minibatches": 2, "update_epochs": 2,
 "total_steps": 100000000, "checkpoint_every": 1000, "env": {}}
JSON
"$mpiexec" --oversubscribe --bind-to none -n 2 "$bin/navenv-train" --config "$tmp/cfg.json" --spawn-server \
  --dataset "$src/datasets/safety.json" --out "$tmp/run" > "$tmp/log" 2>&1 &
job=$!
# Wait until both ranks train (a progress line), then take rank 1's pid from its start line.
for _ in $(seq 200); do
  grep -q "^iter" "$tmp/log" && break
  kill -0 "$job" 2>/dev/null || { cat "$tmp/log"; echo "mpiexec ended early"; exit 1; }
  sleep 0.1
done
grep -q "^iter" "$tmp/log" || { cat "$tmp/log"; echo "no progress line"; exit 1; }
pid1=$(sed -n 's/.* rank 1 of 2, pid \([0-9]*\):.*/\1/p' "$tmp/log")
servers=$(sed -n "s/.*navenv server '\([^']*\)'.*/\1/p" "$tmp/log" | sort -u)
test -n "$pid1"
test "$(echo "$servers" | wc -l)" -eq 2
for s in $servers; do test -e "/dev/shm/navenv-$s"; done
kill -9 "$pid1"
start=$(date +%s)
rc=0
for _ in $(seq 300); do kill -0 "$job" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$job" 2>/dev/null; then cat "$tmp/log"; echo "the run outlived its killed rank by 30 s"; exit 1; fi
wait "$job" || rc=$?
job=
echo "mpiexec ended $(( $(date +%s) - start )) s after the kill, status $rc"
test "$rc" -ne 0
grep -Eq "process rank 1 with PID [0-9]+ on node .* (exited on signal|was killed)" "$tmp/log" || { cat "$tmp/log"; echo "no message names rank 1"; exit 1; }
# The servers (children of the ranks, PR_SET_PDEATHSIG) go and take their segments with them.
for _ in $(seq 50); do
  left=0
  for s in $servers; do
    pgrep -f -- "--name $s " > /dev/null && left=1
    [ -e "/dev/shm/navenv-$s" ] && left=1
  done
  [ $left -eq 0 ] && break
  sleep 0.1
done
for s in $servers; do
  if pgrep -f -- "--name $s " > /dev/null; then echo "server $s outlived the run"; exit 1; fi
  if [ -e "/dev/shm/navenv-$s" ]; then echo "segment of $s left behind"; exit 1; fi
done
echo ok
