#!/usr/bin/env bash
# A rank that is stopped (SIGSTOP: alive, but never reaching the next collective) does not hang
# the others forever: after --mpi-timeout seconds in one collective call the waiting rank names
# itself and the call and exits, mpirun ends the job (the stopped rank too), and no
# navenv-server child and no shared-memory segment is left behind.
# Usage: stop.sh BIN_DIR SOURCE_DIR MPIEXEC
set -euo pipefail
bin=$1
src=$2
mpiexec=$3
source "$(dirname "$0")/two_ranks.sh"
start_run --mpi-timeout 3
kill -STOP "$pid1"
wait_end "SIGSTOP of rank 1 (timeout 3 s)"
grep -Eq "navenv-train: error: .* rank 0: MPI_[A-Za-z]+.* has waited [0-9]+ s for the other ranks" "$log" \
  || { cat "$log"; echo "no message names the waiting rank and its call"; exit 1; }
# mpirun kills the stopped rank (SIGKILL works on a stopped process); a zombie is dead.
for _ in $(seq 50); do
  state=$(ps -o stat= -p "$pid1" || true)
  case "$state" in "" | Z*) break ;; esac
  sleep 0.1
done
case "$state" in "" | Z*) ;; *) echo "the stopped rank $pid1 outlived the job (state $state)"; exit 1 ;; esac
no_leftovers
echo ok
