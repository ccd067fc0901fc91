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

# The third-party libraries a test file runs against (CTest sets it per Gymnasium version for the
# files that use them, from ../shared/thirdparty); before navenv is imported, which looks for them.
THIRDPARTY = os.path.join(SOURCE_DIR, os.pardir, "shared", "thirdparty")
for p in reversed([p for p in os.environ.get("NAVENV_PYTHONPATH", "").split(os.pathsep) if p]):
    sys.path.insert(0, p)
if os.path.isfile(os.path.join(PACKAGE_DIR, "navenv", "__init__.py")) and PACKAGE_DIR not in sys.path:
    sys.path.insert(0, PACKAGE_DIR)
try:
    import navenv  # noqa: F401
    SKIP_REASON = None
except ImportError as e:
    SKIP_REASON = f"the navenv package is not built in {PACKAGE_DIR} ({e}); build with cmake --build --preset release"

# Test modules skip themselves with SKIP_REASON (pytest.skip(..., allow_module_level=True)).


def gymnasium_or_skip(sb3=False):
    """gymnasium (and stable_baselines3 with sb3), or a module-level skip that says why."""
    import pytest
    where = os.path.normpath(THIRDPARTY)
    try:
        import gymnasium
        if sb3:
            import stable_baselines3  # noqa: F401
    except ImportError as e:
        pytest.skip(f"the real {'Stable-Baselines3' if sb3 else 'Gymnasium'} is not importable ({e}): "
                    f"these tests need {where} (absent in a clone without ../shared); CTest puts it on "
                    "NAVENV_PYTHONPATH", allow_module_level=True)
    return gymnasium


def action_table(steps, num_envs, seed=123):
    """Random actions a little beyond the action box (the env clips them), float32."""
    rng = np.random.default_rng(seed)
    a = rng.uniform([-5.5, -0.3], [5.5, 0.3], size=(steps, num_envs, 2))
    return a.astype(np.float32)


def no_segment(name):
    return not os.path.exists(f"/dev/shm/navenv-{name}")


def as_bytes(x):
    """Every byte of a step's or reset's result (tuples, dicts with sorted keys, arrays), so two
    results compare equal exactly when Gymnasium would see the same values, dtypes and masks."""
    if isinstance(x, dict):
        return b"".join(k.encode() + b"=" + as_bytes(v) for k, v in sorted(x.items()))
    if isinstance(x, (tuple, list)):
        return b"(" + b",".join(as_bytes(v) for v in x) + b")"
    a = np.asarray(x)
    return str(a.dtype).encode() + str(a.shape).encode() + a.tobytes()


def rollout(envs, table, seed=None, reset_disabled=False):
    """as_bytes of every reset and step of a rollout with the actions of `table`; with
    reset_disabled, the envs that ended are reset with reset_mask after each step (autoreset
    disabled)."""
    out = [as_bytes(envs.reset(seed=seed))]
    for a in table:
        r = envs.step(a)
        out.append(as_bytes(r))
        ended = r[2] | r[3]
        if reset_disabled and ended.any():
            out.append(as_bytes(envs.reset(options={"reset_mask": ended.copy()})))
    return out
