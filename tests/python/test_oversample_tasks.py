"""Tests of docs/notes/tools/oversample_tasks.py: which training tasks are repeated, that the rest of the
dataset is kept, and that a geometry file of another split or dataset is refused by name."""
import importlib.util
import json
import os
import subprocess
import sys

import pytest

from conftest import SOURCE_DIR

SCRIPT = os.path.join(SOURCE_DIR, "docs", "notes", "tools", "oversample_tasks.py")
spec = importlib.util.spec_from_file_location("oversample_tasks", SCRIPT)
oversample_tasks = importlib.util.module_from_spec(spec)
spec.loader.exec_module(oversample_tasks)


def task(i, m):
    return {"map": m, "start": {"x": float(i)}, "goal": {"x": float(i) + 1}}


DATASET = {"format": "navenv-dataset", "name": "toy", "provenance": "by hand", "maps": [[], []],
           "splits": {"train": [task(0, 0), task(1, 1), task(2, 0), task(3, 1)], "val": [task(9, 0)]}}
# Paths of 10, 35 (at the threshold), unreachable and 50 m.
GEOMETRY = [{"task": 0, "map": 0, "path_m": 10.0}, {"task": 1, "map": 1, "path_m": 35.0},
            {"task": 2, "map": 0, "path_m": None}, {"task": 3, "map": 1, "path_m": 50.0}]


def test_long_tasks_are_repeated_in_place_and_the_rest_is_kept():
    out = oversample_tasks.oversample(DATASET, GEOMETRY, 35.0, 3)
    xs = [t["start"]["x"] for t in out["splits"]["train"]]
    assert xs == [0, 1, 1, 1, 2, 3, 3, 3]
    assert out["splits"]["val"] == DATASET["splits"]["val"] and out["maps"] == DATASET["maps"]
    assert out["provenance"].startswith("by hand; ") and ">= 35 m repeated 3 times" in out["provenance"]
    assert len(DATASET["splits"]["train"]) == 4  # the input is not changed


def test_a_geometry_of_other_tasks_is_refused():
    with pytest.raises(ValueError, match="3 tasks, the training split 4"):
        oversample_tasks.oversample(DATASET, GEOMETRY[:3], 35.0, 2)
    wrong_map = [dict(g, map=1 - g["map"]) if g["task"] == 2 else g for g in GEOMETRY]
    with pytest.raises(ValueError, match="entry 2 is task 2 on map 1, not task 2 on map 0"):
        oversample_tasks.oversample(DATASET, wrong_map, 35.0, 2)


def test_the_program_writes_the_dataset_and_refuses_a_val_geometry(tmp_path):
    ds, geo, out = tmp_path / "d.json", tmp_path / "g.json", tmp_path / "o.json"
    ds.write_text(json.dumps(DATASET))
    geo.write_text(json.dumps({"summary": {"split": "train"}, "per_task": GEOMETRY}))
    run = [sys.executable, SCRIPT, "--dataset", str(ds), "--geometry", str(geo), "-o", str(out)]
    r = subprocess.run(run, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert len(json.loads(out.read_text())["splits"]["train"]) == 6  # tasks 1 and 3 twice
    assert "6 training tasks (2 of 4 at >= 35 m, each 2 times)" in r.stdout
    geo.write_text(json.dumps({"summary": {"split": "val"}, "per_task": GEOMETRY}))
    r = subprocess.run(run, capture_output=True, text=True)
    assert r.returncode == 1 and "g.json: is of the val split, not train" in r.stderr
