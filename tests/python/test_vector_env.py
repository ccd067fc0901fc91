"""navenv.make_vec and navenv.Env in this process, without Gymnasium (Debian's Python has none):
the three autoreset modes checked against the C++ programs (navenv-replay), the infos and their
masks, Gymnasium's seeding, reset_mask, views, groups, bad input, pickling and the shipped
datasets. tests/python/test_gymnasium.py checks the same against the real Gymnasium."""
import json
import os
import pickle
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from conftest import BIN_DIR, PACKAGE_DIR, SAFETY, SKIP_REASON, action_table, as_bytes, rollout

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402

MODES = ("next-step", "same-step", "disabled")


def test_shapes_dtypes_spaces_and_spec():
    with navenv.make_vec(SAFETY, 4, seed=1) as envs:
        d = envs.obs_dim
        s = envs.navenv_spec
        assert envs.num_envs == 4 and s["obs_dim"] == d == len(s["obs_fields"]) == len(s["obs_low"])
        assert envs.spec is None and envs.render_mode is None and envs.render() is None
        assert envs.metadata["autoreset_mode"] is navenv.AutoresetMode.NEXT_STEP
        assert s["autoreset"] == "next-step" and s["seed"] == 1 and s["env_spec_version"] == 2
        assert s["split"] == "train" and s["dataset"]["num_tasks"] == 70
        sp = envs.single_observation_space
        assert sp.shape == (d,) and sp.dtype == np.float32 and sp.is_bounded()
        assert np.array_equal(sp.low[:39], np.zeros(39)) and np.array_equal(sp.high[:39], np.full(39, 10))
        assert envs.observation_space.shape == (4, d)
        assert envs.single_action_space.shape == (2,)
        assert np.array_equal(envs.single_action_space.low, np.float32(s["action_low"]))
        assert np.array_equal(envs.single_action_space.high, np.float32(s["action_high"]))
        assert envs.action_space.shape == (4, 2)
        obs, infos = envs.reset()
        assert obs.shape == (4, d) and obs.dtype == np.float32 and sp.contains(obs[0])
        assert set(infos) == {"task_id", "_task_id"} and infos["task_id"].dtype == np.int32
        act = envs.action_space.sample()
        assert envs.action_space.contains(act)
        obs, rew, term, trunc, infos = envs.step(act)
        assert obs.shape == (4, d) and obs.dtype == np.float32
        assert rew.shape == (4,) and rew.dtype == np.float32
        assert term.dtype == np.bool_ and trunc.dtype == np.bool_ and term.shape == trunc.shape == (4,)
        assert set(infos) == set(navenv.INFO_FIELDS) | {"_" + k for k in navenv.INFO_FIELDS}
        assert infos["cost"].dtype == np.float32 and infos["collision"].dtype == np.bool_
        assert all(infos["_" + k].all() for k in navenv.INFO_FIELDS)
    # The table's info column says where each field goes; every field is somewhere.
    assert set(navenv.INFO_FIELDS) | set(navenv.END_FIELDS) | {"obs", "final_obs", "reward", "terminated",
                                                               "truncated", "env_id", "next_task_id"} \
        == set(navenv.STEP_FIELDS)
    assert navenv.RESET_FIELDS == ("task_id",)


def test_fallback_box():
    if navenv.HAVE_GYMNASIUM:
        pytest.skip("Gymnasium is importable: navenv.Box is gymnasium.spaces.Box")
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


STEP_ONLY = [k for k in navenv.INFO_FIELDS if k not in navenv.RESET_FIELDS]


@pytest.mark.parametrize("mode", MODES)
def test_episode_end_in_each_mode_matches_navenv_replay(tmp_path, mode):
    # One env, ordered: it runs train tasks 0, 1, ... Full throttle and hard left hits a block.
    envs = navenv.make_vec(SAFETY, 1, order="ordered", autoreset_mode=mode)
    obs, infos = envs.reset()
    steps = np.tile(np.float32([[5.0, 0.26]]), (250, 1))
    lines = replay(0, steps, tmp_path)
    next_first = replay(1, steps[:1], tmp_path)[0]
    assert np.array_equal(obs[0], np.float32(lines[0]["obs"])) and infos["task_id"][0] == 0
    for t, line in enumerate(lines[1:]):
        obs, rew, term, trunc, infos = envs.step(steps[t:t + 1])
        assert rew[0] == np.float32(line["reward"]), t
        assert term[0] == line["terminated"] and trunc[0] == line["truncated"]
        if not (term[0] or trunc[0]):
            assert np.array_equal(obs[0], np.float32(line["obs"])), t
            assert infos["cost"][0] == np.float32(line["cost"]), t
            assert infos["min_clearance"][0] == np.float32(line["min_clearance"])
            assert infos["collision"][0] == line["collision"] and infos["elapsed_step"][0] == t + 1
            assert "final_obs" not in infos and "episode_return" not in infos
            continue
        assert t == len(lines) - 2 and line["outcome"] == "collision"
        end = {"episode_return": np.float32(line["episode_return"]), "episode_cost": np.float32(line["episode_cost"]),
               "episode_length": t + 1, "outcome": 2, "episode_min_clearance": np.float32(line["episode_min_clearance"])}
        if mode == "same-step":
            # obs is the next task's first; the last step's obs and info are final_obs/final_info.
            assert np.array_equal(obs[0], np.float32(next_first["obs"]))
            assert infos["_final_obs"][0] and infos["_final_info"][0]
            assert np.array_equal(infos["final_obs"][0], np.float32(line["obs"]))
            fin = infos["final_info"]
            assert fin["task_id"][0] == 0 and fin["collision"][0] and fin["cost"][0] == np.float32(line["cost"])
            assert all(fin[k][0] == v and fin["_" + k][0] for k, v in end.items())
            assert fin["episode_length"].dtype == np.int32 and fin["outcome"].dtype == np.uint8
            # Top level: the new episode's reset info only (Gymnasium's SyncVectorEnv).
            assert infos["task_id"][0] == 1 and infos["_task_id"][0]
            assert all(not infos["_" + k][0] and infos[k][0] == 0 for k in STEP_ONLY)
            assert "episode_return" not in infos
            break
        # next-step, disabled: the last observation and the episode's figures, at the top level.
        assert np.array_equal(obs[0], np.float32(line["obs"]))
        assert "final_obs" not in infos and "final_info" not in infos
        assert infos["task_id"][0] == 0 and infos["collision"][0]
        assert all(infos[k][0] == v and infos["_" + k][0] for k, v in end.items())
        assert envs.navenv_spec["outcomes"][infos["outcome"][0]] == "collision"
        if mode == "disabled":
            with pytest.raises(ValueError, match="env 0: its episode has ended and autoreset is disabled"):
                envs.step(steps[:1])
            obs, infos = envs.reset(options={"reset_mask": np.ones(1, bool)})
            assert np.array_equal(obs[0], np.float32(next_first["obs"])) and infos["task_id"][0] == 1
            break
        # next-step: the next step starts task 1 whatever the action, reward 0, no flags.
        obs, rew, term, trunc, infos = envs.step(np.float32([[np.float32(-3), 0.1]]))
        assert np.array_equal(obs[0], np.float32(next_first["obs"]))
        assert rew[0] == 0 and not term[0] and not trunc[0]
        assert infos["task_id"][0] == 1 and infos["_task_id"][0]
        assert all(not infos["_" + k][0] and infos[k][0] == 0 for k in STEP_ONLY)
        # ... and the step after is task 1's first step.
        obs, *_ = envs.step(steps[:1])
        assert np.array_equal(obs[0], np.float32(replay(1, steps[:1], tmp_path)[1]["obs"]))
        break
    else:
        pytest.fail("the episode did not end")
    envs.close()


@pytest.mark.parametrize("mode", MODES)
def test_masks_with_many_envs(mode):
    envs = navenv.make_vec(SAFETY, 8, seed=3, autoreset_mode=mode)
    envs.reset()
    seen = restarted_seen = 0
    restarted = np.zeros(8, bool)
    for a in action_table(500, 8):
        obs, rew, term, trunc, infos = envs.step(a)
        ended = term | trunc
        # Where an env restarted (next-step) or ended (same-step), its step keys are absent and 0.
        gone = restarted if mode == "next-step" else ended if mode == "same-step" else np.zeros(8, bool)
        for k in STEP_ONLY:
            assert np.array_equal(infos["_" + k], ~gone), k
            assert not infos[k][gone].any()
        assert infos["_task_id"].all()
        assert np.array_equal(rew[restarted], np.zeros(restarted.sum())) or mode != "next-step"
        restarted_seen += restarted.sum()
        if mode == "next-step":
            restarted = ended.copy()
        if mode == "disabled" and ended.any():
            envs.reset(options={"reset_mask": ended.copy()})
        if not ended.any():
            assert "final_obs" not in infos and "episode_length" not in infos
            continue
        seen += 1
        if mode == "same-step":
            fin = infos["final_info"]
            for k in ("_final_obs", "_final_info"):
                assert np.array_equal(infos[k], ended)
            assert not infos["final_obs"][~ended].any() and not fin["episode_length"][~ended].any()
            assert np.array_equal(fin["episode_length"][ended], fin["elapsed_step"][ended])
            assert all(np.array_equal(fin["_" + k], ended) for k in navenv.INFO_FIELDS + navenv.END_FIELDS)
        else:
            assert np.array_equal(infos["_episode_length"], ended) and not infos["episode_length"][~ended].any()
            assert np.array_equal(infos["episode_length"][ended], infos["elapsed_step"][ended])
            assert "final_obs" not in infos
    assert seen > 0 and (mode != "next-step" or restarted_seen > 0)


def test_same_step_keeps_the_bytes_of_navenv_train():
    # Same-step is what the C++ VecEnv always did: obs, rewards, flags and final_obs agree with
    # the other modes' ending steps, and with navenv-replay above.
    table = action_table(300, 6)
    same = navenv.make_vec(SAFETY, 6, seed=2, autoreset_mode="same-step")
    nxt = navenv.make_vec(SAFETY, 6, seed=2, autoreset_mode="next-step")
    same.reset()
    nxt.reset()
    for a in table[:40]:  # before any episode ends (the shortest lasts longer)
        r1, r2 = same.step(a), nxt.step(a)
        assert as_bytes(r1) == as_bytes(r2)


def test_gymnasium_seeding():
    n = 5
    table = action_table(200, n)
    envs = navenv.make_vec(SAFETY, n, seed=0)
    a = rollout(envs, table, seed=7)
    assert rollout(envs, table, seed=[7 + i for i in range(n)]) == a  # int S: env i gets S + i
    assert rollout(navenv.make_vec(SAFETY, n, seed=99), table, seed=7) == a  # whatever came before
    assert rollout(envs, table, seed=8) != a
    # Env i seeded with s runs what one env reset with seed s runs.
    for i in (0, 3):
        one = navenv.make_vec(SAFETY, 1)
        obs, infos = one.reset(seed=7 + i)
        o, inf = envs.reset(seed=7)
        assert np.array_equal(o[i], obs[0]) and inf["task_id"][i] == infos["task_id"][0]
        single = navenv.Env(SAFETY)
        so, sinfo = single.reset(seed=7 + i)
        assert np.array_equal(so, obs[0]) and sinfo["task_id"] == infos["task_id"][0]
    # None in a list: that env goes on with its stream.
    envs.reset(seed=3)
    _, i1 = envs.reset(seed=[None, 10, None, 11, None])
    twin = navenv.make_vec(SAFETY, n, seed=0)
    twin.reset(seed=3)
    _, i2 = twin.reset()
    _, i3 = twin.reset(seed=[10 + 0, 10, 10, 11, 10])
    assert i1["task_id"][[0, 2, 4]].tolist() == i2["task_id"][[0, 2, 4]].tolist()
    assert i1["task_id"][[1, 3]].tolist() == i3["task_id"][[1, 3]].tolist()
    # np_random, Gymnasium's generator for the caller's own draws, is seeded by an int seed.
    envs.reset(seed=42)
    x = envs.np_random.random()
    envs.reset(seed=42)
    assert envs.np_random.random() == x and envs.np_random_seed == 42


def test_reset_mask():
    envs = navenv.make_vec(SAFETY, 4, seed=1, autoreset_mode="disabled")
    obs0, _ = envs.reset(seed=5)
    a = action_table(3, 4)
    for x in a:
        obs, *_ = envs.step(x)
    mask = np.array([False, True, False, True])
    obs1, infos = envs.reset(seed=20, options={"reset_mask": mask})
    assert np.array_equal(obs1[~mask], obs[~mask])  # the others' rows as they were
    assert np.array_equal(infos["_task_id"], mask) and not infos["task_id"][~mask].any()
    fresh, finf = navenv.make_vec(SAFETY, 4).reset(seed=20)
    assert np.array_equal(obs1[mask], fresh[mask]) and np.array_equal(infos["task_id"][mask], finf["task_id"][mask])
    envs.step(a[0])  # the kept envs go on, the reset ones start


@pytest.mark.parametrize("bad, message", [
    (dict(seed=-1), "seed -1 outside"),
    (dict(seed=2**64 - 2), "outside"),  # env 3 would get 2**64 + 1
    (dict(seed=[1, 2]), "2 seeds for 4 envs"),
    (dict(seed=[1, 2, "3", 4]), "seed of env 2"),
    (dict(seed=1.5), "seed must be None, an integer or a list"),
    (dict(options={"reset_mask": [True] * 4}), "reset_mask'] must be a bool numpy array"),
    (dict(options={"reset_mask": np.ones(3, bool)}), r"shape \(4,\)"),
    (dict(options={"reset_mask": np.zeros(4, bool)}), "selects no env"),
    (dict(options={"reset_maks": np.ones(4, bool)}), r"options \['reset_maks'\] are not supported"),
])
def test_bad_resets_are_refused(bad, message):
    envs = navenv.make_vec(SAFETY, 4, seed=1)
    with pytest.raises(ValueError, match=message):
        envs.reset(**bad)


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
        m = r1[4]["_cost"]
        assert np.array_equal(r1[4]["cost"][m], r2[4]["cost"][m])
        assert np.shares_memory(r2[0], first_view)  # the same buffer every step
        assert not np.shares_memory(r1[0], o1)
    # A view follows the env; a copy does not.
    before = first_view.copy()
    viewed.step(table[0])
    assert not np.array_equal(first_view, before)
    viewed.close()
    copied.close()


def _arrays(x):
    """Every ndarray of a step's result (tuples, dicts, final_info), in a fixed order."""
    if isinstance(x, np.ndarray):
        return [x]
    if isinstance(x, dict):
        return [a for k in sorted(x) for a in _arrays(x[k])]
    if isinstance(x, (tuple, list)):
        return [a for v in x for a in _arrays(v)]
    return []


@pytest.mark.parametrize("mode", MODES)
def test_copies_are_the_callers_whatever_it_keeps(mode):
    # copy=True: every array is the caller's. The env fills again an array it handed out only
    # once nothing else holds it (python/src/env_module.cpp, StepResult's Ring): what a caller
    # keeps (results, single arrays, views of them, weak references, arrays reshaped in place)
    # never changes, and an env whose results are all dropped gives a keeping twin's bytes.
    n = 6
    dropping = navenv.make_vec(SAFETY, n, seed=5, autoreset_mode=mode)
    keeping = navenv.make_vec(SAFETY, n, seed=5, autoreset_mode=mode)
    assert as_bytes(dropping.reset()) == as_bytes(keeping.reset())
    kept, weak = [], []
    import weakref
    prev_obs = None
    for t, a in enumerate(action_table(400, n, seed=7)):
        r = keeping.step(a)
        assert as_bytes(dropping.step(a)) == as_bytes(r)
        arrays = _arrays(r)
        for x in arrays:  # fresh: its own memory, nothing shared with another array of the step
            if x.flags.writeable:
                assert x.flags.owndata and x.base is None
        owned = [x for x in arrays if x.flags.writeable]
        assert not any(np.shares_memory(x, y) for i, x in enumerate(owned) for y in owned[i + 1:])
        if prev_obs is not None:
            assert not np.shares_memory(r[0], prev_obs)
        prev_obs = r[0]
        if mode == "disabled" and (r[2] | r[3]).any():
            m = (r[2] | r[3]).copy()
            assert as_bytes(dropping.reset(options={"reset_mask": m})) == \
                as_bytes(keeping.reset(options={"reset_mask": m}))
        k = t % 5
        if k == 0:
            kept.append((r, as_bytes(r)))  # the whole result
        elif k == 1:
            kept.append((r[0][:, :3], r[0][:, :3].copy()))  # a view of obs
        elif k == 2:
            x = r[4]["cost"]
            weak.append((weakref.ref(x), x.copy()))  # only a weak reference
        elif k == 3:
            x = r[0]
            x.shape = (-1,)  # reshaped in place, then dropped
        elif k == 4 and ("episode_length" in r[4] or "final_info" in r[4]):
            kept.append((r[4], as_bytes(r[4])))  # an infos dict with the episode fields
        del r, arrays, owned
    for value, before in kept:
        assert (as_bytes(value) if not isinstance(value, np.ndarray) else value.tobytes()) == \
            (before if not isinstance(before, np.ndarray) else before.tobytes())
    for ref, before in weak:
        x = ref()
        assert x is None or np.array_equal(x, before)
    dropping.close()
    keeping.close()


@pytest.mark.parametrize("mode", ("next-step", "same-step"))
def test_group_pair_in_process_matches_step(mode):
    table = action_table(200, 7)
    whole = navenv.make_vec(SAFETY, 7, seed=4, autoreset_mode=mode)
    grouped = navenv.make_vec(SAFETY, 7, seed=4, groups=3, autoreset_mode=mode)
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
            rows = slice(first, first + count)
            assert g == g_expected
            assert np.array_equal(o, obs[rows]) and np.array_equal(r, rew[rows])
            for k in navenv.INFO_FIELDS:
                assert np.array_equal(inf[k], infos[k][rows]) and np.array_equal(inf["_" + k], infos["_" + k][rows])
            assert ("final_obs" in inf) == bool((te | tr).any()) or mode == "next-step"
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
    for a in table:  # float64 and lists are cast (same kind)
        assert np.array_equal(envs.step(a.astype(np.float64).tolist())[0], twin.step(a)[0])


@pytest.mark.parametrize("kwargs, message", [
    (dict(dataset="/nonexistent/d.json"), "/nonexistent/d.json.*no such file, nor a shipped dataset"),
    (dict(dataset="safety7000"), "safety7000.*shipped dataset.*safety700"),
    (dict(num_envs=0), "num_envs must be >= 1"),
    (dict(split="test"), "test"),
    (dict(order="shuffled"), "order 'shuffled'"),
    (dict(groups=5, num_envs=4), "groups must be in"),
    (dict(config={"reward": {"w_gaol": 1}}), "w_gaol"),
    (dict(config={"episode": {"frame_stack": 0}}), "frame_stack"),
    (dict(seed=-3), "seed must be"),
    (dict(config=3), "config must be"),
    (dict(autoreset_mode="sometimes"), "autoreset_mode 'sometimes'"),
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
    assert a.navenv_spec["env_config"] == b.navenv_spec["env_config"]
    obs, _ = a.reset()
    assert a.single_observation_space.contains(obs[0])


def test_close_is_idempotent_and_final():
    envs = navenv.make_vec(SAFETY, 2, copy=False)
    obs, _ = envs.reset()
    envs.close(terminate=True)  # Gymnasium's close(**kwargs)
    envs.close()
    assert envs.closed
    with pytest.raises(RuntimeError, match="closed"):
        envs.step(np.zeros((2, 2), np.float32))
    assert obs.shape == (2, envs.obs_dim)  # the buffer outlives close (not to be used, but no crash)
    with navenv.make_vec(SAFETY, 1) as e:
        e.reset()
    assert e.closed


def test_pickle_makes_the_same_envs_again():
    table = action_table(60, 3)
    envs = navenv.make_vec(SAFETY, 3, seed=4, autoreset_mode="same-step", config={"episode": {"frame_stack": 2}})
    envs.reset()
    envs.step(table[0])
    again = pickle.loads(pickle.dumps(envs))  # its arguments, not its state
    assert repr(again) == repr(envs)
    assert rollout(again, table, seed=1) == rollout(navenv.make_vec(SAFETY, 3, seed=4, autoreset_mode="same-step",
                                                                      config={"episode": {"frame_stack": 2}}),
                                                    table, seed=1)
    single = pickle.loads(pickle.dumps(navenv.Env(SAFETY, split="val")))
    assert single.navenv_spec["split"] == "val"


def test_single_env_without_gymnasium():
    env = navenv.Env(SAFETY, seed=3)
    obs, info = env.reset(seed=11)
    assert obs.shape == env.observation_space.shape and obs.dtype == np.float32
    assert env.observation_space.contains(obs) and set(info) == {"task_id"} and isinstance(info["task_id"], np.int32)
    vec = navenv.make_vec(SAFETY, 1, autoreset_mode="disabled")
    vo, _ = vec.reset(seed=11)
    for t, a in enumerate(action_table(300, 1)):
        obs, rew, term, trunc, info = env.step(a[0])
        vo, vr, vt, vtr, vi = vec.step(a)
        assert np.array_equal(obs, vo[0]) and rew == vr[0] and isinstance(rew, float)
        assert isinstance(term, bool) and isinstance(trunc, bool) and (term, trunc) == (vt[0], vtr[0])
        assert env.observation_space.contains(obs)
        for k, v in info.items():  # numpy scalars of the vector's dtypes; flags as Python bools
            assert v == vi[k][0] and (type(v) is bool if vi[k].dtype == np.bool_ else v.dtype == vi[k].dtype), k
        if term or trunc:
            assert set(navenv.END_FIELDS) <= set(info)
            with pytest.raises(ValueError, match="its episode has ended"):
                env.step(a[0])
            break
    else:
        pytest.fail("no episode ended")
    with pytest.raises(ValueError, match=r"action of shape \(3,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="render_mode 'human'"):
        navenv.Env(SAFETY, render_mode="human")


def test_shipped_datasets_from_any_folder(tmp_path):
    assert navenv.shipped_datasets() == ["polamp12", "polamp12-dynamic", "safety", "safety-dynamic", "safety700"]
    code = textwrap.dedent(f"""
        import sys
        sys.path.insert(0, {PACKAGE_DIR!r})
        import navenv
        e = navenv.make_vec("safety700", 2)
        print(e.navenv_spec["dataset"]["path"].endswith("/navenv/data/safety700.json"), e.navenv_spec["dataset"]["num_tasks"],
              navenv.Env("polamp12", split="val").navenv_spec["dataset"]["num_tasks"])
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=tmp_path)
    assert r.stdout.split() == ["True", "700", "240"], r.stderr
    # The shipped copies are the repository's datasets, byte for byte.
    for name in navenv.shipped_datasets():
        with open(navenv.dataset_path(name), "rb") as f, open(os.path.join(os.path.dirname(SAFETY), name + ".json"),
                                                              "rb") as g:
            assert f.read() == g.read(), name


@pytest.mark.parametrize("num_envs", [2**31, 10**7, navenv.MAX_ENVS + 1, -2**40])
def test_num_envs_beyond_the_limit_is_refused_before_any_allocation(num_envs):
    # Was TypeError (2**31, beyond a C++ int) and, for 10**7, bad_alloc after 10 s.
    with pytest.raises(ValueError, match=rf"num_envs must be >= 1 and <= {navenv.MAX_ENVS} .*MAX_ENVS.*got {num_envs}"):
        navenv.make_vec(SAFETY, num_envs)
    with pytest.raises(ValueError, match=rf"groups must be >= 1 and <= {navenv.MAX_ENVS}"):
        navenv.make_vec(SAFETY, 2, groups=num_envs)
    assert navenv.MAX_ENVS == 65536
