"""Every ```python block of docs/python.md and README.md runs as written (from the repository
root, as the docs say), so the code a reader copies works: with the real Gymnasium and
Stable-Baselines3 of ../shared/thirdparty (CTest runs this file once per Gymnasium version), and
without them the blocks that need neither."""
import os
import re
import subprocess
import sys

import pytest

from conftest import PACKAGE_DIR, SKIP_REASON, SOURCE_DIR

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)


def _importable(name):
    r = subprocess.run([sys.executable, "-c", f"import {name}"], capture_output=True,
                       env=dict(os.environ, PYTHONPATH=os.environ.get("NAVENV_PYTHONPATH", "")))
    return r.returncode == 0


HAVE = {"gymnasium": _importable("gymnasium"), "stable_baselines3": _importable("stable_baselines3")}
BLOCKS = []
for doc in ("docs/python.md", "README.md"):
    with open(os.path.join(SOURCE_DIR, doc)) as f:
        text = f.read()
    for i, m in enumerate(re.finditer(r"^```python\n(.*?)^```", text, re.S | re.M)):
        line = text[:m.start()].count("\n") + 1
        BLOCKS.append(pytest.param(m.group(1), id=f"{doc}:{line}"))


def test_there_are_blocks_for_each_library():
    code = "".join(b.values[0] for b in BLOCKS)
    assert "import gymnasium" in code and "stable_baselines3" in code and "navenv.evaluate" in code


@pytest.mark.parametrize("code", BLOCKS)
def test_block_runs(code, tmp_path):
    for lib, ok in HAVE.items():
        if not ok and re.search(rf"^\s*(import|from) {lib}\b", code, re.M):
            pytest.skip(f"needs {lib}, which is not importable here (../shared/thirdparty)")
    script = tmp_path / "block.py"
    script.write_text(code)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([PACKAGE_DIR, os.environ.get("NAVENV_PYTHONPATH", "")]),
               SB3_LOGDIR=str(tmp_path / "sb3"))  # SB3 makes a log folder per learn(), in /tmp by default
    r = subprocess.run([sys.executable, str(script)], cwd=SOURCE_DIR, capture_output=True, text=True, env=env,
                       timeout=240)
    assert r.returncode == 0, r.stderr[-3000:]
