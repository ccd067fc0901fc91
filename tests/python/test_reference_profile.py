"""The reference profile (env/configs/polamp.json) from Python: the env and the vector env take it
by path, give its 196-value observation in the frame of the line to the goal, and step like the
C++ fixtures (tests/env/polamp_model.test.cpp): the straight run from the front axle (8, 17) to
(28, 17) reaches the goal on step 80 with -1 a step and 0 on the goal step."""
import json
import math
import os

import numpy as np
import pytest

from conftest import SKIP_REASON, SOURCE_DIR

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402

PROFILE = os.path.join(SOURCE_DIR, "env", "configs", "polamp.json")


def straight_task_dataset(path):
    rear = lambda x, y: {"x": x - 2.5, "y": y, "theta": 0.0, "v": 0.0, "gamma": 0.0}  # noqa: E731
    blocks = [{"cx": cx, "cy": cy, "theta": 0, "half_length": 7, "half_width": 5}
              for cx, cy in ((8, 9), (28, 9), (8, 25), (28, 25))]
    task = {"map": 0, "start": rear(8, 17), "goal": rear(28, 17)}
    path.write_text(json.dumps({"format": "navenv-dataset", "format_version": 1, "name": "straight", "version": 1,
                                "maps": [{"obstacles": blocks}], "splits": {"train": [task], "val": [task]}}))
    return str(path)


def test_the_profile_steps_like_the_fixtures(tmp_path):
    env = navenv.make_vec(straight_task_dataset(tmp_path / "d.json"), 1, config=PROFILE)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (1, 196)
    newest = obs[0, 147:]
    assert newest[39] == 20.0 and newest[40] == 0.0  # dx along the line, dy 0
    assert newest[10] == pytest.approx(3 / math.sin(2 * math.pi * 10 / 39), abs=1e-6)
    for k in range(1, 81):
        obs, r, term, trunc, info = env.step(np.array([[1.0, 0.0]], np.float32))
        assert r[0] == (0.0 if k == 80 else -1.0)
        assert bool(term[0]) == (k == 80)
    assert info["goal_reached"][0]


def test_the_default_is_not_the_profile(tmp_path):
    env = navenv.make_vec(straight_task_dataset(tmp_path / "d.json"), 1)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (1, 49)
