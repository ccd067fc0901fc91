"""pip install of the repository (pyproject.toml, setup.py) into a fresh venv that sees the system's
numpy (--system-site-packages; --no-build-isolation, since there is no package index), then the
installed package from a folder outside the repository: make_vec on a shipped dataset, the
installed navenv-server, and gymnasium.make("navenv/Safety-v0") when ../shared/thirdparty has
Gymnasium 1.3.0. The install compiles the extension modules and navenv-server from scratch in a
temporary build dir (2-4 minutes on 2 cores; CTest: label pip, timeout 1200 s, run serially)."""
import os
import subprocess
import sys
import textwrap

import pytest

from conftest import SOURCE_DIR, THIRDPARTY

GYMNASIUM = os.path.join(THIRDPARTY, "gymnasium-1.3.0")

# Runs in the venv with the arguments VENV and WITH_GYMNASIUM (0 or 1).
CHECK = textwrap.dedent("""
    import os, sys
    import numpy as np
    import navenv
    venv, with_gym = os.path.realpath(sys.argv[1]), sys.argv[2] == "1"
    package = os.path.dirname(os.path.realpath(navenv.__file__))
    assert package.startswith(venv + os.sep), f"navenv imported from {package}, not from the venv {venv}"
    assert navenv.HAVE_GYMNASIUM == with_gym
    envs = navenv.make_vec("safety700", 2)
    obs, _ = envs.reset(seed=1)
    for _ in range(5):
        obs, rewards, *_ = envs.step(envs.action_space.sample())
    assert obs.shape[0] == 2 and np.isfinite(rewards).all()
    envs.close()
    assert navenv.server_binary() == os.path.join(package, "bin", "navenv-server"), navenv.server_binary()
    with navenv.spawn_server("safety", 2) as srv:
        envs = srv.connect()
        envs.reset(seed=1)
        obs, *_ = envs.step(envs.action_space.sample())
        assert obs.shape[0] == 2
        envs.close()
    if with_gym:
        import gymnasium
        env = gymnasium.make("navenv/Safety-v0")
        obs, _ = env.reset(seed=0)
        env.step(env.action_space.sample())
        env.close()
    print("installed navenv works:", package)
""")


def run(args, **kwargs):
    return subprocess.run(args, capture_output=True, text=True, **kwargs)


@pytest.fixture(scope="module")
def venv(tmp_path_factory):
    """A venv with navenv pip-installed from SOURCE_DIR, or a skip that names the missing package."""
    root = tmp_path_factory.mktemp("pip")
    venv = str(root / "venv")
    made = run([sys.executable, "-m", "venv", "--system-site-packages", venv])
    if made.returncode != 0:
        pytest.skip(f"{sys.executable} -m venv failed (python3-venv missing?): {made.stderr.strip()[-300:]}")
    python, pip = os.path.join(venv, "bin", "python"), os.path.join(venv, "bin", "pip")
    if not os.path.isfile(pip) or run([pip, "--version"]).returncode != 0:
        pytest.skip("the venv has no working pip (install python3-pip and python3-venv)")
    if run([python, "-c", "import setuptools, wheel"]).returncode != 0:
        pytest.skip("setuptools or wheel is missing (install python3-setuptools and python3-wheel)")
    env = dict(os.environ)
    # The whole build in a fresh temporary dir (setup.py's NAVENV_PIP_BUILD_DIR): every run
    # compiles from scratch and nothing is written into the source tree. --no-index: a missing
    # dependency fails at once instead of waiting for an unreachable index.
    env.update(NAVENV_PIP_BUILD_DIR=str(root / "build"), PIP_NO_INDEX="1", PIP_DISABLE_PIP_VERSION_CHECK="1")
    installed = run([pip, "install", "--no-build-isolation", SOURCE_DIR], env=env, cwd=str(root))
    assert installed.returncode == 0, f"pip install failed:\n{installed.stdout[-3000:]}\n{installed.stderr[-5000:]}"
    return venv


@pytest.mark.parametrize("with_gym", [False, True], ids=["plain", "gymnasium"])
def test_installed_package_works_outside_the_repo(venv, with_gym, tmp_path):
    if with_gym and not os.path.isdir(GYMNASIUM):
        pytest.skip(f"no {os.path.normpath(GYMNASIUM)} (absent in a clone without ../shared)")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NAVENV_SERVER")}
    if with_gym:
        env["PYTHONPATH"] = GYMNASIUM
    out = run([os.path.join(venv, "bin", "python"), "-c", CHECK, venv, "1" if with_gym else "0"], env=env,
              cwd=str(tmp_path), timeout=120)
    assert out.returncode == 0, f"{out.stdout}\n{out.stderr}"
    assert "installed navenv works" in out.stdout
