#!/usr/bin/env bash
# A rank that is stopped (SIGSTOP: alive, but never reaching the next collective) does not hang
# the others forever: after --mpi-timeout seconds in one collective call the waiting rank names
# itself and the call and exits, mpirun ends the job, and no navenv-server child and no
# shared-memory segment is left behind.
# Usage: stop.sh BIN_DIR SOURCE_DIR MPIEXEC
set -euo pipefail
bin=$1
src=$2
mpiexec=$3
tmp=$(mktemp -d)
export TMPDIR=$tmp/scratch
mkdir -p "$TMPDIR"
job=
pid1=
trap '[ -n "$job" ] && kill -9 "$job" 2>/dev/null; rm -rf "$tmp"' EXIT
cat > "$tmp/cfg.json" <<JSON
{"num_envs": 8, "groups": 2, "rollout_steps": 64, "num_minibatches": 2, "update_epochs": 2,
 "total_steps": 100000000, "checkpoint_every": 1000, "env": {}}
JSON
"$mpiexec" --oversubscribe --bind-to none -n 2 "$bin/navenv-train" --config "$tmp/cfg.json" --spawn-server \
  --dataset "$src/datasets/safety.json" --out "$tmp/run" --mpi-timeout 3 > "$tmp/log" 2>&1 &
job=$!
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
kill -STOP "$pid1"
start=$(date +%s)
rc=0
for _ in $(seq 300); do kill -0 "$job" 2>/dev/null || break; sleep 0.1; done
if kill -0 "$job" 2>/dev/null; then cat "$tmp/log"; echo "the run outlived its stopped rank by 30 s"; exit 1; fi
wait "$job" || rc=$?
job=
echo "mpiexec ended $(( $(date +%s) - start )) s after the stop (timeout 3 s), status $rc"
test "$rc" -ne 0
grep -Eq "navenv-train: error: .* rank 0: MPI_[A-Za-z]+.* has waited [0-9]+ s for the other ranks" "$tmp/log" \
  || { cat "$tmp/log"; echo "no message names the waiting rank and its call"; exit 1; }
# mpirun kills the stopped rank (SIGKILL works on a stopped process); a zombie left for init to
# reap is dead.
for _ in $(seq 50); do
  state=$(ps -o stat= -p "$pid1" || true)
  case "$state" in "" | Z*) break ;; esac
  sleep 0.1
done
case "$state" in "" | Z*) ;; *) echo "the stopped rank $pid1 outlived the job (state $state)"; exit 1 ;; esac
pid1=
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
