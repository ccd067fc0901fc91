"""Input files through the Python package: a FIFO or a device given as a dataset, an env config,
an agent config or a policy is refused at once, naming what it is (it used to wait forever in
open(), holding the GIL, so Ctrl-C did not stop it either); empty paths are refused, not read as
the current directory. Each call runs in a child interpreter with a timeout, so a hang is this
test's failure, not CTest's."""
import os
import subprocess
import sys
import textwrap

import pytest

from conftest import PACKAGE_DIR, SAFETY, SKIP_REASON

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)

CALLS = {
    "dataset": "navenv.make_vec(PATH, 2)",
    "env config": "navenv.make_vec(SAFETY, 2, config=PATH)",
    "config": "navenv.agent.load_config(PATH)",
    "policy or checkpoint": "navenv.agent.read_policy(PATH)",
}


def outcome(call, path):
    """What `call` with PATH = path raises, from a child interpreter given 20 s."""
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {PACKAGE_DIR!r})
        import navenv, navenv.agent
        PATH, SAFETY = {path!r}, {SAFETY!r}
        try:
            {call}
            print("OK")
        except Exception as e:
            print(type(e).__name__ + ": " + str(e))
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=20)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


@pytest.mark.parametrize("what", sorted(CALLS))
def test_a_fifo_is_refused_at_once(tmp_path, what):
    fifo = str(tmp_path / "input.json")
    os.mkfifo(fifo)
    got = outcome(CALLS[what], fifo)
    assert got.startswith("ValueError: ") and f"{fifo}: is a FIFO, not a" in got, got


@pytest.mark.parametrize("what", sorted(CALLS))
def test_a_device_is_refused_without_reading_it(what):
    got = outcome(CALLS[what], "/dev/zero")
    assert got.startswith("ValueError: ") and "/dev/zero: is a character device, not a" in got, got


@pytest.mark.parametrize("what", sorted(CALLS))
def test_an_empty_path_is_refused(what):
    got = outcome(CALLS[what], "")
    assert got.startswith("ValueError: ") and "empty path for" in got, got
