"""The recipes of examples/ (docs/results.md, "Gymnasium and SB3 recipes") run from the command
line for a few iterations: SB3's PPO through navenv.sb3.VecEnv and the CleanRL-style PPO over
Gymnasium's wrappers, each writing its curve of val figures. The full runs are experiments for
the docs, not tests."""
import csv
import os
import subprocess
import sys

import pytest

from conftest import PACKAGE_DIR, SKIP_REASON, SOURCE_DIR, gymnasium_or_skip

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
gymnasium_or_skip()
EXAMPLES = os.path.join(SOURCE_DIR, "examples")


def run(script, args, tmp_path):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([PACKAGE_DIR, os.environ.get("NAVENV_PYTHONPATH", "")]))
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, script), *args, "--out", str(tmp_path / "run")],
                       capture_output=True, text=True, env=env, timeout=240, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    with open(tmp_path / "run" / "curve.csv") as f:
        rows = list(csv.DictReader(f))
    return r.stdout, rows


def test_sb3_recipe_runs(tmp_path):
    gymnasium_or_skip(sb3=True)
    out, rows = run("sb3_ppo.py", ["--steps", str(3 * 16 * 64), "--num-envs", "16", "--rollout-steps", "64",
                                   "--eval-every", "1"], tmp_path)
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3] and int(rows[-1]["global_step"]) == 3 * 16 * 64
    assert 0 <= float(rows[-1]["val_success_rate"]) <= 100 and "val SR" in out
    assert os.path.isfile(tmp_path / "run" / "model.zip") and os.path.isfile(tmp_path / "run" / "vecnormalize.pkl")


def test_cleanrl_recipe_runs(tmp_path):
    out, rows = run("cleanrl_ppo.py", ["--total-timesteps", str(3 * 16 * 64), "--num-envs", "16", "--num-steps",
                                       "64", "--eval-every", "1"], tmp_path)
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3] and int(rows[-1]["global_step"]) == 3 * 16 * 64
    assert 0 <= float(rows[-1]["val_success_rate"]) <= 100 and "val SR" in out


@pytest.mark.parametrize("script", ["sb3_ppo.py", "cleanrl_ppo.py"])
def test_recipes_answer_help(script):
    r = subprocess.run([sys.executable, os.path.join(EXAMPLES, script), "--help"], capture_output=True, text=True,
                       env=dict(os.environ, PYTHONPATH=os.pathsep.join([PACKAGE_DIR,
                                                                        os.environ.get("NAVENV_PYTHONPATH", "")])))
    assert r.returncode == 0 and "usage:" in r.stdout
