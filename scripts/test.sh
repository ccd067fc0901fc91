#!/usr/bin/env bash
# Every test: bootstrap, format check, configure, build, ctest. Usage: scripts/test.sh [PRESET] [ctest args...]
# PRESET is release (default), debug, asan-ubsan or tsan (see CMakePresets.json).
# NAVENV_BUILD_TARGET limits the build to one target (e.g. navenv-protocol-tests).
set -euo pipefail
cd "$(dirname "$0")/.."
preset=${1:-release}
[ $# -gt 0 ] && shift
bash scripts/bootstrap.sh
bash scripts/check_format.sh
cmake --preset "$preset" >/dev/null
cmake --build --preset "$preset" -j "$(nproc)" ${NAVENV_BUILD_TARGET:+--target "$NAVENV_BUILD_TARGET"}
ctest --preset "$preset" -j "$(nproc)" "$@"
