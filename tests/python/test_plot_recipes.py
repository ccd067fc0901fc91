"""scripts/figures/plot_recipes.py: reads both curve formats (navenv-train's val_curve.csv, the recipes'
curve.csv), reports each run's first crossing of the target, and refuses what it cannot read."""
import json
import os
import subprocess
import sys

from conftest import SOURCE_DIR

SCRIPT = os.path.join(SOURCE_DIR, "scripts", "figures", "plot_recipes.py")


def test_first_crossing_of_both_formats(tmp_path):
    a, b = tmp_path / "train", tmp_path / "recipe"
    a.mkdir()
    b.mkdir()
    (a / "val_curve.csv").write_text("iteration,env_steps,wall_time_s,success_rate\n20,327680,5.0,40\n"
                                     "40,655360,10.5,91.4\n60,983040,16.0,100\n")
    (b / "curve.csv").write_text("iteration,global_step,train_seconds,val_success_rate\n5,81920,8.2,10\n"
                                 "10,163840,16.9,88.57\n")
    out = tmp_path / "c.png"
    r = subprocess.run([sys.executable, SCRIPT, "-o", str(out), f"T={a}", f"R={b}"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert rows[0]["run"] == "T" and rows[0]["first_steps"] == 655360 and rows[0]["first_seconds"] == 10.5
    assert rows[1]["run"] == "R" and rows[1]["first_steps"] is None and rows[1]["best_sr"] == 88.57
    assert out.stat().st_size > 1000


def test_refuses_a_folder_without_a_curve(tmp_path):
    r = subprocess.run([sys.executable, SCRIPT, "-o", str(tmp_path / "c.png"), str(tmp_path)],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "neither val_curve.csv nor curve.csv" in r.stderr
