"""Tests of docs/notes/tools/compare_tasks.py's line test: how close the straight start-goal line comes to
an obstacle, against distances worked out by hand (the script needs numpy only)."""
import importlib.util
import math
import os

import numpy as np
import pytest

from conftest import SOURCE_DIR

spec = importlib.util.spec_from_file_location("compare_tasks", os.path.join(SOURCE_DIR, "docs", "notes", "tools", "compare_tasks.py"))
compare_tasks = importlib.util.module_from_spec(spec)
spec.loader.exec_module(compare_tasks)

# x in [9, 11], y in [-5, 5]
WALL = compare_tasks.corners(10.0, 0.0, 0.0, 1.0, 5.0)


@pytest.mark.parametrize("a, b, want", [
    ((0, 0), (20, 0), 0.0),              # straight through the wall
    ((9.5, 0), (10.5, 0), 0.0),          # wholly inside it
    ((0, 7), (20, 7), 2.0),              # past it, 2 m above its top edge
    ((0, 0), (8, 0), 1.0),               # stops 1 m short of its left edge
    ((12, 8), (12, 20), math.sqrt(10)),  # nearest to its corner (11, 5), from the end (12, 8)
])
def test_segment_distance_is_the_hand_computed_one(a, b, want):
    got = compare_tasks.segment_distance(np.array(a, float), np.array(b, float), WALL)
    assert got == pytest.approx(want, abs=1e-12)


def test_a_turned_wall_is_measured_in_its_own_frame():
    # The same wall turned by 90 degrees spans x in [5, 15], y in [-1, 1]: the line y = 2 passes
    # 1 m above it, the line x = 4 1 m to its left.
    turned = compare_tasks.corners(10.0, 0.0, math.pi / 2, 1.0, 5.0)
    assert compare_tasks.segment_distance(np.array([0.0, 2.0]), np.array([20.0, 2.0]), turned) == pytest.approx(1.0)
    assert compare_tasks.segment_distance(np.array([4.0, -9.0]), np.array([4.0, 9.0]), turned) == pytest.approx(1.0)
