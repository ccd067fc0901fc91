#!/usr/bin/env bash
# Installs the Debian packages navenv needs, only those missing; silent when all are there.
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config
      libbox2d-dev libeigen3-dev libboost-dev nlohmann-json3-dev catch2 libcli11-dev
      python3-numpy python3-matplotlib clang-format-14
      clang-14 libclang-rt-14-dev  # the libFuzzer targets (scripts/fuzz.sh)
      pybind11-dev python3-dev python3-pytest  # the Python package (python/) and its tests
      python3-venv python3-setuptools python3-wheel python3-pip  # pip install . (setup.py) and its test
      python3-cloudpickle python3-pandas python3-typing-extensions  # Gymnasium and SB3 (../shared/thirdparty) in the tests
      python3-torch libopenblas0-pthread  # the PyTorch learner, on OpenBLAS rather than the reference BLAS
      libopenmpi-dev openmpi-bin  # data-parallel training (mpirun navenv-train)
      chromium)  # only for the test of navenv-render's HTML animation (tests/env/render_html.test.sh)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
[ ${#missing[@]} -eq 0 ] && exit 0
echo "bootstrap: installing ${missing[*]}"
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
echo "bootstrap: done"
