"""navenv.make_vec: the Gymnasium VectorEnv contract in this process, checked against the C++
programs (navenv-replay) and the step-field table."""
import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from conftest import BIN_DIR, PACKAGE_DIR, SAFETY, SKIP_REASON, action_table

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402


def test_shapes_dtypes_spaces_and_spec():
    with navenv.make_vec(SAFETY, 4, seed=1) as envs:
        d = envs.obs_dim
        assert envs.num_envs == 4 and envs.spec["obs_dim"] == d == len(envs.spec["obs_fields"])
        assert envs.single_observation_space.shape == (d,)
        assert envs.single_observation_space.dtype == np.float32
        assert envs.observation_space.shape == (4, d)
        assert envs.single_action_space.shape == (2,)
        assert np.array_equal(envs.single_action_space.low, np.float32(envs.spec["action_low"]))
        assert np.array_equal(envs.single_action_space.high, np.float32(envs.spec["action_high"]))
        assert envs.action_space.shape == (4, 2)
        assert envs.metadata["autoreset_mode"] == navenv.vector.SAME_STEP
        assert envs.spec["autoreset"] == "same-step" and envs.spec["seed"] == 1
        assert envs.spec["split"] == "train" and envs.spec["dataset"]["num_tasks"] == 70
        obs, infos = envs.reset()
        assert obs.shape == (4, d) and obs.dtype == np.float32
        assert infos["cost"].dtype == np.float32 and infos["cost"].shape == (4,)
        assert np.array_equal(infos["env_id"], np.arange(4))
        assert "final_obs" not in infos and "episode" not in infos
        act = envs.action_space.sample()
        assert envs.action_space.contains(act)
        obs, rew, term, trunc, infos = envs.step(act)
        assert obs.shape == (4, d) and obs.dtype == np.float32
        assert rew.shape == (4,) and rew.dtype == np.float32
        assert term.dtype == np.bool_ and trunc.dtype == np.bool_ and term.shape == trunc.shape == (4,)
        # Every step field the VectorEnv does not return under a name of its own is in infos.
        assert set(navenv.INFO_FIELDS) <= set(infos)
        assert set(navenv.INFO_FIELDS) | {"obs", "final_obs", "reward", "terminated", "truncated",
                                          "episode_return", "episode_cost", "episode_length",
                                          "outcome", "episode_min_clearance"} == set(navenv.STEP_FIELDS)
        assert infos["cost"].dtype == np.float32 and infos["task_id"].dtype == np.int32


def test_fallback_box():
    box = navenv.Box(np.float32([-1, -2]), np.float32([1, 2]), (2,), np.float32)
    assert box.shape == (2,) and box.dtype == np.float32
    x = box.sample()
    assert box.contains(x) and x.dtype == np.float32
    assert not box.contains(np.float32([3, 0])) and not box.contains(np.zeros(3, np.float32))
    unbounded = navenv.Box(-np.inf, np.inf, (5,), np.float32)
    assert unbounded.sample().shape == (5,) and not unbounded.is_bounded()


def replay(task, actions, tmp_path, split="train"):
    csv = tmp_path / f"actions-{task}.csv"
    csv.write_text("a,omega\n" + "".join(f"{a!r},{w!r}\n" for a, w in actions.astype(float)))
    out = subprocess.run([os.path.join(BIN_DIR, "navenv-replay"), "--dataset", SAFETY, "--split", split,
                          "--task", str(task), "--actions", str(csv)],
                         check=True, capture_output=True, text=True).stdout
    return [json.loads(line) for line in out.splitlines()]


def test_autoreset_and_final_obs_match_navenv_replay(tmp_path):
    # One env, ordered: it runs train tasks 0, 1, ... Full throttle and hard left hits a block.
    envs = navenv.make_vec(SAFETY, 1, order="ordered")
    obs, infos = envs.reset()
    steps = np.tile(np.float32([[5.0, 0.26]]), (250, 1))
    lines = replay(0, steps, tmp_path)
    assert np.array_equal(obs[0], np.float32(lines[0]["obs"]))
    assert infos["task_id"][0] == 0
    for t, line in enumerate(lines[1:]):
        obs, rew, term, trunc, infos = envs.step(steps[t:t + 1])
        assert rew[0] == np.float32(line["reward"]), t
        assert infos["cost"][0] == np.float32(line["cost"]), t
        assert infos["min_clearance"][0] == np.float32(line["min_clearance"])
        assert term[0] == line["terminated"] and trunc[0] == line["truncated"]
        assert infos["collision"][0] == line["collision"]
        if not (term[0] or trunc[0]):
            assert np.array_equal(obs[0], np.float32(line["obs"])), t
            assert "final_obs" not in infos and "_episode" not in infos
            continue
        # The episode ended: final_obs is replay's last observation; obs the next task's first.
        assert t == len(lines) - 2 and line["outcome"] == "collision"
        assert infos["_final_obs"][0] and infos["_final_info"][0] and infos["_episode"][0]
        assert np.array_equal(infos["final_obs"][0], np.float32(line["obs"]))
        assert np.array_equal(obs[0], np.float32(replay(1, steps[:1], tmp_path)[0]["obs"]))
        ep = infos["episode"]
        assert ep["r"][0] == np.float32(line["episode_return"]) and ep["r"].dtype == np.float32
        assert ep["c"][0] == np.float32(line["episode_cost"]) and ep["c"].dtype == np.float32
        assert ep["l"][0] == line["episode_length"] == t + 1 and ep["l"].dtype == np.int32
        assert ep["min_clearance"][0] == np.float32(line["episode_min_clearance"])
        assert envs.spec["outcomes"][ep["outcome"][0]] == "collision" and ep["outcome"].dtype == np.uint8
        assert infos["final_info"]["task_id"][0] == 0 and infos["next_task_id"][0] == 1
        assert infos["final_info"]["_cost"][0] and infos["final_info"]["episode"] is ep
        break
    else:
        pytest.fail("the episode did not end")
    envs.close()


def test_final_obs_masks_with_many_envs():
    envs = navenv.make_vec(SAFETY, 8, seed=3)
    envs.reset()
    seen = 0
    for a in action_table(400, 8):
        obs, rew, term, trunc, infos = envs.step(a)
        ended = term | trunc
        if not ended.any():
            assert "final_obs" not in infos
            continue
        seen += 1
        for k in ("_final_obs", "_final_info", "_episode"):
            assert np.array_equal(infos[k], ended)
        # copy=True: rows where nothing ended are zero, not stale.
        assert not infos["final_obs"][~ended].any() and not infos["episode"]["l"][~ended].any()
        assert (infos["episode"]["l"][ended] > 0).all()
        assert np.array_equal(infos["episode"]["l"][ended], infos["elapsed_step"][ended])
    assert seen > 0


def rollout(envs, table, seed=None):
    """Every returned byte of a rollout, as one bytes object per step."""
    obs, infos = envs.reset(seed=seed)
    out = [obs.tobytes() + b"".join(v.tobytes() for v in infos.values())]
    for a in table:
        obs, rew, term, trunc, infos = envs.step(a)
        b = [obs.tobytes(), rew.tobytes(), term.tobytes(), trunc.tobytes()]
        for k, v in sorted(infos.items()):
            if isinstance(v, dict):
                b += [k.encode()] + [x.tobytes() for _, x in sorted(v.items()) if isinstance(x, np.ndarray)]
            else:
                b += [k.encode(), v.tobytes()]
        out.append(b"".join(b))
    return out


def test_reset_seed_is_deterministic():
    table = action_table(300, 6)
    fresh = rollout(navenv.make_vec(SAFETY, 6, seed=5), table)
    used = navenv.make_vec(SAFETY, 6, seed=0)
    rollout(used, table[:123])  # another history first
    assert rollout(used, table, seed=5) == fresh
    assert rollout(used, table, seed=5) == fresh  # and again
    assert rollout(used, table, seed=6) != fresh
    assert rollout(navenv.make_vec(SAFETY, 6, seed=5), table) == fresh  # run to run


def test_copy_false_views_are_the_buffers():
    table = action_table(50, 4)
    copied, viewed = navenv.make_vec(SAFETY, 4, seed=2), navenv.make_vec(SAFETY, 4, seed=2, copy=False)
    assert copied.copy and not viewed.copy
    o1, _ = copied.reset()
    o2, _ = viewed.reset()
    first_view = o2
    for a in table:
        r1, r2 = copied.step(a), viewed.step(a)
        assert np.array_equal(r1[0], r2[0]) and np.array_equal(r1[1], r2[1])
        assert np.array_equal(r1[4]["cost"], r2[4]["cost"])
        assert np.shares_memory(r2[0], first_view)  # the same buffer every step
        assert not np.shares_memory(r1[0], o1)
    # A view follows the env; a copy does not.
    before = first_view.copy()
    viewed.step(table[0])
    assert not np.array_equal(first_view, before)
    viewed.close()
    copied.close()


def test_group_pair_in_process_matches_step():
    table = action_table(120, 7)
    whole = navenv.make_vec(SAFETY, 7, seed=4)
    grouped = navenv.make_vec(SAFETY, 7, seed=4, groups=3)
    assert grouped.groups == ((0, 3), (3, 2), (5, 2)) and grouped.num_groups == 3
    whole.reset()
    grouped.reset()
    for a in table:
        obs, rew, term, trunc, infos = whole.step(a)
        for g in (2, 0, 1):
            first, count = grouped.groups[g]
            grouped.send(g, a[first:first + count])
        assert grouped.in_flight == 3
        for g_expected in (2, 0, 1):
            g, o, r, te, tr, inf = grouped.recv()
            first, count = grouped.groups[g]
            assert g == g_expected
            assert np.array_equal(o, obs[first:first + count]) and np.array_equal(r, rew[first:first + count])
            assert np.array_equal(inf["env_id"], np.arange(first, first + count))
            if "episode" in infos:
                assert np.array_equal(inf.get("_episode", np.zeros(count, bool)), infos["_episode"][first:first + count])
    with pytest.raises(RuntimeError, match="no group in flight"):
        grouped.recv()
    grouped.send(0, table[0][:3])
    with pytest.raises(RuntimeError, match="already in flight"):
        grouped.send(0, table[0][:3])
    with pytest.raises(RuntimeError, match="in flight"):
        grouped.step(table[0])
    grouped.recv()
    with pytest.raises(ValueError, match="group 3 outside"):
        grouped.send(3, table[0][:2])


def test_bad_actions_are_refused_and_change_nothing():
    table = action_table(40, 4)
    envs, twin = navenv.make_vec(SAFETY, 4, seed=8), navenv.make_vec(SAFETY, 4, seed=8)
    envs.reset()
    twin.reset()
    with pytest.raises(ValueError, match=r"shape \(4, 3\), expected \(4, 2\)"):
        envs.step(np.zeros((4, 3), np.float32))
    with pytest.raises(ValueError, match=r"shape \(8,\)"):
        envs.step(np.zeros(8, np.float32))
    with pytest.raises(ValueError, match="complex128 cannot be cast"):
        envs.step(np.zeros((4, 2), np.complex128))
    with pytest.raises(ValueError, match="cannot be cast"):
        envs.step(np.full((4, 2), "1"))
    bad = table[0].copy()
    bad[2, 1] = np.nan
    with pytest.raises(ValueError, match="env 2: non-finite action"):
        envs.step(bad)
    big = table[0].astype(np.float64)
    big[3, 0] = 1e300  # finite as float64, inf as float32
    with pytest.raises(ValueError, match="env 3: non-finite"):
        envs.step(big)
    with pytest.raises(ValueError, match="seed"):
        envs.reset(seed=-1)
    with pytest.raises(ValueError, match="options"):
        envs.reset(options={"reset_mask": [True] * 4})
    for a in table:  # float64 and lists are cast (same kind)
        assert np.array_equal(envs.step(a.astype(np.float64).tolist())[0], twin.step(a)[0])


@pytest.mark.parametrize("kwargs, message", [
    (dict(dataset="/nonexistent/d.json"), "/nonexistent/d.json"),
    (dict(num_envs=0), "num_envs must be >= 1"),
    (dict(split="test"), "test"),
    (dict(order="shuffled"), "order 'shuffled'"),
    (dict(groups=5, num_envs=4), "groups must be in"),
    (dict(config={"reward": {"w_gaol": 1}}), "w_gaol"),
    (dict(config={"episode": {"frame_stack": 0}}), "frame_stack"),
    (dict(seed=-3), "seed must be"),
    (dict(config=3), "config must be"),
])
def test_bad_arguments_raise_value_error(kwargs, message):
    args = dict(dataset=SAFETY, num_envs=2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        navenv.make_vec(**args)


def test_config_dict_and_file(tmp_path):
    cfg = {"episode": {"frame_stack": 2}}
    path = tmp_path / "env.json"
    path.write_text(json.dumps(cfg))
    a, b = navenv.make_vec(SAFETY, 2, config=cfg), navenv.make_vec(SAFETY, 2, config=str(path))
    assert a.obs_dim == b.obs_dim == 2 * navenv.make_vec(SAFETY, 1).obs_dim
    assert a.spec["env_config"] == b.spec["env_config"]


def test_close_is_idempotent_and_final():
    envs = navenv.make_vec(SAFETY, 2, copy=False)
    obs, _ = envs.reset()
    envs.close()
    envs.close()
    assert envs.closed
    with pytest.raises(RuntimeError, match="closed"):
        envs.step(np.zeros((2, 2), np.float32))
    assert obs.shape == (2, envs.obs_dim)  # the buffer outlives close (not to be used, but no crash)
    with navenv.make_vec(SAFETY, 1) as e:
        e.reset()
    assert e.closed


def test_uses_gymnasium_when_it_can_be_imported(tmp_path):
    # Gymnasium is not packaged for Debian 12: a stand-in with its names checks the import path.
    pkg = tmp_path / "gymnasium"
    (pkg / "spaces").mkdir(parents=True)
    (pkg / "vector").mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "spaces" / "__init__.py").write_text(textwrap.dedent("""
        class Box:
            def __init__(self, low, high, shape=None, dtype=None, seed=None):
                self.low, self.high, self.shape, self.dtype = low, high, shape, dtype
    """))
    (pkg / "vector" / "__init__.py").write_text(
        "import enum\nclass AutoresetMode(enum.Enum):\n    SAME_STEP = 'SameStep'\n")
    code = textwrap.dedent(f"""
        import sys
        sys.path[:0] = [{str(tmp_path)!r}, {PACKAGE_DIR!r}]
        import gymnasium, navenv
        e = navenv.make_vec({SAFETY!r}, 2)
        assert navenv.HAVE_GYMNASIUM and type(e.action_space) is gymnasium.spaces.Box
        assert e.metadata["autoreset_mode"] is gymnasium.vector.AutoresetMode.SAME_STEP
        assert e.single_observation_space.shape == (e.obs_dim,)
        print("ok")
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.stdout.strip() == "ok", r.stderr
