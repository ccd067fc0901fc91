#!/usr/bin/env bash
# Regenerates the shipped datasets with their recorded seeds; tests/env/generate.test.cpp checks
# that this gives the committed bytes. Usage: scripts/make_datasets.sh [BUILD_DIR]
# (default build/release, configured and built with the release preset when missing).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/release}
tool=$build/bin/navenv-dataset
if [ ! -x "$tool" ]; then
  cmake --preset release >/dev/null
  cmake --build "$build" -j "$(nproc)" --target navenv-dataset
fi
"$tool" generate --layout safety --seed 2023 --train 70 --val 35 -o datasets/safety.json
# The same layout, seed and val split (val draws from its own stream) with 100 training tasks per goal type.
"$tool" generate --layout safety --seed 2023 --train 700 --val 35 -o datasets/safety700.json
"$tool" generate --layout polamp12 --seed 2023 --train 1200 --val 240 -o datasets/polamp12.json
# safety's tasks (the same seed: the same starts and goals as safety700) plus 1..3 moving obstacles each.
"$tool" generate --layout safety-dynamic --seed 2023 --train 700 --val 35 --moving-min 1 --moving-max 3 \
  -o datasets/safety-dynamic.json
# polamp12's tasks (the same seed: the same starts and goals as polamp12.json) plus 1..3 moving obstacles each.
"$tool" generate --layout polamp12-dynamic --seed 2023 --train 1200 --val 240 --moving-min 1 --moving-max 3 \
  -o datasets/polamp12-dynamic.json
"$tool" validate datasets/safety.json
"$tool" validate datasets/safety700.json
"$tool" validate datasets/polamp12.json
"$tool" validate datasets/safety-dynamic.json
"$tool" validate datasets/polamp12-dynamic.json
