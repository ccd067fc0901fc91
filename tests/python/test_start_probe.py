"""Tests of docs/notes/tools/start_probe.py: a start a centimetre from a wall, facing it, is boxed in; one
in the open is not; the probe drives the env's own collision test and agrees with the generator's creep
check on the shipped polamp12 dataset."""
import importlib.util
import json
import os

import pytest

from conftest import SKIP_REASON, SOURCE_DIR

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402

spec = importlib.util.spec_from_file_location("start_probe", os.path.join(SOURCE_DIR, "docs", "notes", "tools", "start_probe.py"))
start_probe = importlib.util.module_from_spec(spec)
spec.loader.exec_module(start_probe)


def state(x, y, theta):
    return {"x": x, "y": y, "theta": theta, "v": 0.0, "gamma": 0.0}


def test_a_start_facing_a_wall_is_boxed_in_and_one_in_the_open_is_not(tmp_path):
    # The wall spans x in [9, 11]; the car's front bumper is 3.15 m ahead of its rear axle
    # (length 3.8 - rear overhang 0.65), so a rear axle at x = 5.84 leaves 1 cm.
    wall = {"cx": 10.0, "cy": 0.0, "theta": 0.0, "half_length": 1.0, "half_width": 5.0}
    goal = state(0.0, 12.0, 0.0)
    d = {"format": "navenv-dataset", "format_version": 1, "name": "probe", "version": 1, "provenance": "test",
         "maps": [{"obstacles": [wall]}],
         "splits": {"train": [{"map": 0, "start": state(-20.0, 0.0, 0.0), "goal": goal}],
                    "val": [{"map": 0, "start": state(5.84, 0.0, 0.0), "goal": goal},
                            {"map": 0, "start": state(-20.0, 0.0, 3.14159), "goal": goal},
                            {"map": 0, "start": state(4.0, 0.0, 0.0), "goal": goal}]}}
    path = tmp_path / "probe.json"
    path.write_text(json.dumps(d))
    rows = start_probe.probe(navenv, str(path), "val")
    assert [r["task"] for r in rows] == [0, 1, 2]
    assert rows[0]["boxed_in"] and rows[0]["escape_steps"] <= 2
    assert not rows[1]["boxed_in"] and rows[1]["collides"] == {"left": None, "right": None, "straight": None}
    # 1.84 m from the wall: driving straight on hits it after the 30 creeping steps (0.3 m, then
    # 1 m/s), and turning the wheels fully while creeping is enough to drive round it.
    c = rows[2]["collides"]
    assert c["straight"] is not None and c["straight"] > start_probe.CREEP_STEPS
    assert c["left"] is None and c["right"] is None and not rows[2]["boxed_in"]


def test_no_shipped_polamp12_start_is_stuck_within_the_creep_that_the_generator_checks():
    # The generator (version 3) draws again any start whose three manoeuvres all touch a block
    # within the creep; the probe drives the same manoeuvres through the env, so it must agree.
    for split in ("train", "val"):
        rows = start_probe.probe(navenv, os.path.join(SOURCE_DIR, "datasets", "polamp12.json"), split)
        stuck = [r["task"] for r in rows if r["boxed_in"] and r["escape_steps"] <= start_probe.CREEP_STEPS]
        assert stuck == [], f"{split} tasks {stuck} cannot creep out of their starts"
