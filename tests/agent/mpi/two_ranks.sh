# Sourced by kill.sh and stop.sh: a two-rank navenv-train run to break, and the checks after it.
# Expects bin, src, mpiexec; sets tmp, job, log, pid1 (rank 1's pid) and servers.
tmp=$(mktemp -d)
export TMPDIR=$tmp/scratch
mkdir -p "$TMPDIR"
job=
log=$tmp/log
trap '[ -n "$job" ] && kill -9 "$job" 2>/dev/null; rm -rf "$tmp"' EXIT

# start_run [navenv-train flags...]: both ranks training (a progress line), each with its server.
start_run() {
  cat > "$tmp/cfg.json" <<JSON
{"num_envs": 8, "groups": 2, "rollout_steps": 64, "num_minibatches": 2, "update_epochs": 2,
 "total_steps": 100000000, "checkpoint_every": 1000, "env": {}}
JSON
  "$mpiexec" --oversubscribe --bind-to none -n 2 "$bin/navenv-train" --config "$tmp/cfg.json" \
    --spawn-server --dataset "$src/datasets/safety.json" --out "$tmp/run" "$@" > "$log" 2>&1 &
  job=$!
  for _ in $(seq 200); do
    grep -q "^iter" "$log" && break
    kill -0 "$job" 2>/dev/null || { cat "$log"; echo "mpiexec ended early"; exit 1; }
    sleep 0.1
  done
  grep -q "^iter" "$log" || { cat "$log"; echo "no progress line"; exit 1; }
  pid1=$(sed -n 's/.* rank 1 of 2, pid \([0-9]*\):.*/\1/p' "$log")
  servers=$(sed -n "s/.*navenv server '\([^']*\)'.*/\1/p" "$log" | sort -u)
  test -n "$pid1"
  test "$(echo "$servers" | wc -l)" -eq 2
  for s in $servers; do test -e "/dev/shm/navenv-$s"; done
}

# wait_end WHAT: mpiexec ends within 30 s of WHAT, with a failure status; sets start/rc.
wait_end() {
  start=$(date +%s)
  rc=0
  for _ in $(seq 300); do kill -0 "$job" 2>/dev/null || break; sleep 0.1; done
  if kill -0 "$job" 2>/dev/null; then cat "$log"; echo "the run outlived $1 by 30 s"; exit 1; fi
  wait "$job" || rc=$?
  job=
  echo "mpiexec ended $(( $(date +%s) - start )) s after $1, status $rc"
  test "$rc" -ne 0
}

# no_leftovers: the servers (children of the ranks, PR_SET_PDEATHSIG) go and take their segments.
no_leftovers() {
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
}
