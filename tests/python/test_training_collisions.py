"""scripts/figures/training_collisions.py: collision rates weighted by the episodes that ended, the
early window by env steps, the late one by iterations, group means, and clear refusals."""
import json
import os
import subprocess
import sys

from conftest import SOURCE_DIR

SCRIPT = os.path.join(SOURCE_DIR, "scripts", "figures", "training_collisions.py")
HEADER = "iteration,env_steps,episodes,collision_rate,mean_episode_cost,lambda\n"


def run_dir(tmp_path, name, rows):
    d = tmp_path / name
    d.mkdir()
    (d / "metrics.csv").write_text(HEADER + "".join(",".join(map(str, r)) + "\n" for r in rows))
    return d


def run(*args):
    return subprocess.run([sys.executable, SCRIPT, *args], capture_output=True, text=True)


def test_rates_by_window_and_group_means(tmp_path):
    # 4 iterations of 1,000 steps; the third ends no episode (its rate column is nan)
    a = run_dir(tmp_path, "a", [(1, 1000, 10, 50.0, 3.0, 0), (2, 2000, 30, 10.0, 5.0, 0),
                                (3, 3000, 0, "nan", 0.0, 0.2), (4, 4000, 20, 0.0, 4.0, 0.1)])
    b = run_dir(tmp_path, "b", [(1, 1000, 10, 20.0, 1.0, 0), (2, 2000, 10, 0.0, 1.0, 0)])
    r = run("--early", "2000", "--last", "2", "--json", f"X-s1={a}", f"X-s2={b}")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    ra, rb = out["rows"]
    assert ra["cr_all"] == (10 * 50 + 30 * 10) / 60  # 13.33: the empty iteration weighs nothing
    assert ra["cr_early"] == (10 * 50 + 30 * 10) / 40  # 20.0: iterations 1-2
    assert ra["cr_last"] == 0.0  # iterations 3-4: only iteration 4 ended episodes, none a collision
    assert ra["lambda_first_iteration"] == 3 and rb["lambda_first_iteration"] is None
    assert ra["episodes"] == 60 and ra["train_cost_all"] == 3.0
    assert rb["cr_all"] == 10.0 and rb["cr_last"] == 10.0
    (mean,) = out["means"]
    assert mean["label"] == "X mean" and mean["runs"] == 2
    assert abs(mean["cr_all"] - (ra["cr_all"] + 10.0) / 2) < 1e-12
    md = run("--early", "2000", f"X-s1={a}")
    assert md.returncode == 0 and "| X-s1 | 0.0 M | 60 | 13.33 / 20.00 / 13.33 | 3 | 3.0 |" in md.stdout


def test_refuses_what_it_cannot_read(tmp_path):
    r = run(f"A={tmp_path}")
    assert r.returncode != 0 and "metrics.csv" in r.stderr
    (tmp_path / "metrics.csv").write_text("iteration,env_steps\n1,10\n")
    r = run(f"A={tmp_path}")
    assert r.returncode != 0 and "not navenv-train's columns" in r.stderr
    r = run(str(tmp_path))
    assert r.returncode != 0 and "expected LABEL=RUN" in r.stderr
