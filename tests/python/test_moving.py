"""Moving obstacles through Python and over the server: a dataset whose tasks carry moving
obstacles gives the same bytes in this process and through navenv-server, the observation grows
by the described obstacles (episode.observe_moving) with their names and bounds in the spec, and
a car that stands still is hit by a moving box, as a collision."""
import json

import numpy as np
import pytest

from conftest import SAFETY, SKIP_REASON, action_table, rollout

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402

# A car shuttling along the vertical corridor through the crossroads, and one driving west in
# the far lane of the start's corridor (tests/env/scenes.hpp's add_movers).
MOVERS = [
    {"motion": "shuttle", "x": 16.6, "y": 6, "v": 1.2, "to": [16.6, 28], "half_length": 2.0, "half_width": 0.9},
    {"motion": "waypoints", "x": 33, "y": 18.9, "v": 0.8, "path": [[-12, 18.9]], "half_length": 2.0,
     "half_width": 0.9},
]


@pytest.fixture(scope="module")
def moving_dataset(tmp_path_factory):
    with open(SAFETY) as f:
        d = json.load(f)
    d["format_version"] = 2
    d["name"] = "safety-with-movers"
    for split in ("train", "val"):
        for t in d["splits"][split]:
            t["moving"] = MOVERS
    path = tmp_path_factory.mktemp("moving") / "moving.json"
    path.write_text(json.dumps(d))
    return str(path)


@pytest.mark.parametrize("observe", [0, 2])
def test_server_gives_the_bytes_of_the_process(moving_dataset, observe):
    config = {"episode": {"observe_moving": observe}}
    table = action_table(300, 4, seed=3)
    local = rollout(navenv.make_vec(moving_dataset, 4, seed=2, config=config), table)
    with navenv.spawn_server(moving_dataset, 4, groups=2, seed=2, config=config) as srv, srv.connect() as envs:
        remote = rollout(envs, table)
    assert remote == local


def test_the_observation_describes_the_moving_obstacles(moving_dataset):
    envs = navenv.make_vec(moving_dataset, 1, split="val", order="ordered",
                           config={"episode": {"observe_moving": 2}})
    spec = envs.navenv_spec
    n = spec["n_rays"]
    assert spec["frame_dim"] == n + 10 + 2 * 5
    names = spec["obs_fields"][n + 10:]
    assert names == [f"moving{m}.{f}" for m in range(2) for f in ("present", "dx", "dy", "dvx", "dvy")]
    obs, _ = envs.reset()
    assert envs.single_observation_space.contains(obs[0])
    slots = obs[0, n + 10:].reshape(2, 5)
    # Which of the two cars is within the 10 m range depends on the task; the present slots come
    # first, nearest first, and lie within the range.
    present = slots[:, 0] == 1
    d = np.hypot(slots[:, 1], slots[:, 2])
    assert np.all(d[present] <= 10.0 + 1e-4)
    assert list(present) == sorted(present, reverse=True)
    if present.all():
        assert d[0] <= d[1]


def test_a_standing_car_is_hit_by_the_crossing_car(moving_dataset, tmp_path):
    # One task: the car stands in the crossroads' west lane, where the shuttle passes.
    with open(moving_dataset) as f:
        d = json.load(f)
    task = d["splits"]["train"][0]
    task["start"] = {"x": 15.3, "y": 17.0, "theta": 0.0, "v": 0.0, "gamma": 0.0}
    task["moving"] = [MOVERS[0]]
    d["splits"]["train"] = [task]
    d["splits"]["val"] = []
    path = tmp_path / "one.json"
    path.write_text(json.dumps(d))
    envs = navenv.make_vec(str(path), 1, autoreset_mode="disabled")
    envs.reset()
    for step in range(1, 200):
        _, _, terminated, _, info = envs.step(np.zeros((1, 2), np.float32))
        if terminated[0]:
            break
    assert terminated[0] and info["collision"][0]
    # The shuttle's front (y 6 + 2.0 + 1.2 t) meets the car's back side (y 16.0) after 8 / 1.2 s.
    assert step == int(np.ceil((16.0 - 8.0) / 0.12 - 1e-9))
