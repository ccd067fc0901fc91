#!/usr/bin/env bash
# Killing one rank of a two-rank navenv-train ends the whole run within seconds, naming the
# rank, and leaves no navenv-server child and no shared-memory segment behind.
# Usage: kill.sh BIN_DIR SOURCE_DIR MPIEXEC
set -euo pipefail
bin=$1
src=$2
mpiexec=$3
source "$(dirname "$0")/two_ranks.sh"
start_run
kill -9 "$pid1"
wait_end "the kill of rank 1"
grep -Eq "process rank 1 with PID [0-9]+ on node .* (exited on signal|was killed)" "$log" \
  || { cat "$log"; echo "no message names rank 1"; exit 1; }
no_leftovers
echo ok
