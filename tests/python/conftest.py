"""Shared set-up of the Python package's tests: find the build (NAVENV_BUILD_DIR, set by CTest;
default build/release) and import navenv from <build>/python, or skip with the reason."""
import os
import sys

import numpy as np

SOURCE_DIR = os.environ.get("NAVENV_SOURCE_DIR") or os.path.abspath(
    os.path.join(os.path.dirname(__file__), os.pardir, os.pardir))
BUILD_DIR = os.environ.get("NAVENV_BUILD_DIR") or os.path.join(SOURCE_DIR, "build", "release")
PACKAGE_DIR = os.path.join(BUILD_DIR, "python")
BIN_DIR = os.path.join(BUILD_DIR, "bin")
SAFETY = os.path.join(SOURCE_DIR, "datasets", "safety.json")

if os.path.isfile(os.path.join(PACKAGE_DIR, "navenv", "__init__.py")) and PACKAGE_DIR not in sys.path:
    sys.path.insert(0, PACKAGE_DIR)
try:
    import navenv  # noqa: F401
    SKIP_REASON = None
except ImportError as e:
    SKIP_REASON = f"the navenv package is not built in {PACKAGE_DIR} ({e}); build with cmake --build --preset release"

# Test modules skip themselves with SKIP_REASON (pytest.skip(..., allow_module_level=True)).


def action_table(steps, num_envs, seed=123):
    """Random actions a little beyond the action box (the env clips them), float32."""
    rng = np.random.default_rng(seed)
    a = rng.uniform([-5.5, -0.3], [5.5, 0.3], size=(steps, num_envs, 2))
    return a.astype(np.float32)


def no_segment(name):
    return not os.path.exists(f"/dev/shm/navenv-{name}")
