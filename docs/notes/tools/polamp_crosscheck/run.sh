#!/bin/sh
# The whole cross-check (README.md): the reference tasks in both modes and both action kinds, the
# wrapper's other cost settings, the probes, the negative controls; then the summary table.
# Sequential, one core, 4-8 minutes (--quick: 3 tasks, 1 seed, 50 probes, well under a minute).
set -e
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../../../.." && pwd)
PY=/usr/bin/python3
REF=${POLAMP_REF:-} BUILD='' TASK_DIR='' OUT=$ROOT/runs/polamp-crosscheck
TASKS=70 SEEDS=3 PROBES=2000

usage() {
  echo "usage: run.sh --ref DIR [--build DIR] [--task-dir DIR] [--out-dir DIR] [--quick]"
  echo "  --ref DIR       the reference files laid out as README.md says (or \$POLAMP_REF)"
  echo "  --build DIR     navenv build directory (default build/release)"
  echo "  --task-dir DIR  POLAMP task folder (default ../shared/polamp/safety from the repository root)"
  echo "  --out-dir DIR   imported datasets, probes, results (default runs/polamp-crosscheck)"
  echo "  --quick         a smoke run: 3 tasks, 1 seed, 50 probes"
}
while [ $# -gt 0 ]; do
  case $1 in
    --ref) REF=$2; shift 2 ;;
    --build) BUILD=$2; shift 2 ;;
    --task-dir) TASK_DIR=$2; shift 2 ;;
    --out-dir) OUT=$2; shift 2 ;;
    --quick) TASKS=3 SEEDS=1 PROBES=50; shift ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; exit 2 ;;
  esac
done
[ -n "$REF" ] || { echo "run.sh: --ref DIR (or \$POLAMP_REF) is required; README.md says how to prepare it" >&2; exit 2; }

RES=$OUT/results
mkdir -p "$RES"
# Only this run's summaries in the table.
rm -f "$RES"/*.summary.json
py() {  # script, then its arguments; the path options go first so that a later --task-dir wins
  script=$1; shift
  nice $PY "$HERE/$script" --ref "$REF" ${BUILD:+--build "$BUILD"} ${TASK_DIR:+--task-dir "$TASK_DIR"} \
    --out-dir "$OUT" "$@"
}
run() {  # name, then compare.py arguments; progress in results/NAME.log
  name=$1; shift
  echo "run.sh: $name" >&2
  if ! py compare.py --name "$name" "$@" > /dev/null 2> "$RES/$name.log"; then
    tail -n 5 "$RES/$name.log" >&2; exit 1
  fi
}
# 1. The reference tasks x seeded random action sequences, until done or 250 steps.
#    box: uniform in the action box; wide: beyond it (both over flags, clipping).
for mode in lib wrapper; do
  for actions in box wide; do
    run $mode-$actions --mode $mode --actions $actions --seeds $SEEDS --tasks $TASKS
  done
done
# 2. The wrapper's other cost settings against the matching navenv keys.
run wrapper-box-indicator --mode wrapper --indicator-cost --nav-keys '{"episode": {"cost": "indicator"}}' \
  --seeds $SEEDS --tasks $TASKS
run wrapper-box-risk1 --mode wrapper --risk-velocity 1.0 --nav-keys '{"episode": {"cost_speed_threshold": 1.0}}' \
  --seeds $SEEDS --tasks $TASKS
# 3. Probes: moving starts next to the blocks, 8 steps of wide actions each.
py make_probes.py --n $PROBES > /dev/null
for mode in lib wrapper; do
  run probe-$mode --mode $mode --actions wide --seeds 1 --tasks $PROBES --horizon 8 --task-dir "$OUT/probe"
done
# 4. Negative controls: the lib reference against navenv's spec defaults and against the wrapper
#    profile; both must differ, or the harness would be blind.
run control-lib-vs-spec --mode lib --nav-config "$HERE/navenv-spec-defaults.json" --seeds $SEEDS --tasks $TASKS
run control-lib-vs-wrapperprofile --mode lib --actions wide --nav-config "$ROOT/env/configs/polamp.json" \
  --seeds $SEEDS --tasks $TASKS
cd "$RES"
$PY "$HERE/summarize.py" lib-box.summary.json lib-wide.summary.json wrapper-box.summary.json \
  wrapper-wide.summary.json wrapper-box-indicator.summary.json wrapper-box-risk1.summary.json \
  probe-lib.summary.json probe-wrapper.summary.json control-lib-vs-spec.summary.json \
  control-lib-vs-wrapperprofile.summary.json | tee SUMMARY.txt
