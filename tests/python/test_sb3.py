"""navenv with the real Stable-Baselines3 2.4.1 (../shared/thirdparty, once per Gymnasium
version): navenv.sb3.VecEnv gives what SB3's own DummyVecEnv over Monitor-wrapped navenv.Env
gives, in this process and over a server; it works under VecNormalize and VecMonitor, and
PPO learns through it; SB3's check_env passes on navenv.Env."""
import warnings

import numpy as np
import pytest

from conftest import SAFETY, SKIP_REASON, action_table, gymnasium_or_skip

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
gymnasium_or_skip(sb3=True)
import navenv  # noqa: E402
import navenv.sb3  # noqa: E402
from stable_baselines3.common.monitor import Monitor  # noqa: E402
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor, VecNormalize  # noqa: E402


def test_sb3_check_env():
    from stable_baselines3.common.env_checker import check_env
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        check_env(navenv.Env(SAFETY))
    assert [str(x.message) for x in w if "symmetric and normalized" not in str(x.message)] == []


def _same_infos(a, b):
    assert set(a) == set(b), sorted(set(a) ^ set(b))
    for k in a:
        if k == "episode":
            assert a[k]["l"] == b[k]["l"] and abs(a[k]["r"] - b[k]["r"]) < 1e-3 * max(1, abs(b[k]["r"]))
        elif k == "terminal_observation":
            assert np.array_equal(a[k], b[k])
        else:
            assert a[k] == b[k] and type(a[k]) is type(b[k]) or float(a[k]) == float(b[k]), k


def _drive(ours, theirs, steps, seed):
    for v in (ours, theirs):
        v.seed(seed)
    o1, o2 = ours.reset(), theirs.reset()
    assert np.array_equal(o1, o2) and ours.reset_infos == [{k: int(v) for k, v in i.items()} for i in theirs.reset_infos]
    done_seen = 0
    for a in action_table(steps, ours.num_envs, seed=seed):
        x, y = ours.step(a), theirs.step(a)
        assert np.array_equal(x[0], y[0]) and np.array_equal(x[1], y[1]) and np.array_equal(x[2], y[2])
        for i, (ia, ib) in enumerate(zip(x[3], y[3])):
            _same_infos(ia, ib)
        done_seen += int(x[2].sum())
        assert [set(r) for r in ours.reset_infos] == [set(r) for r in theirs.reset_infos]
    assert done_seen > 0


def test_vec_env_gives_what_dummy_vec_env_over_monitor_gives():
    ours = navenv.sb3.make_vec_env(SAFETY, 4, unit_actions=False)
    theirs = DummyVecEnv([lambda: Monitor(navenv.Env(SAFETY)) for _ in range(4)])
    _drive(ours, theirs, 400, seed=3)
    assert ours.get_attr("render_mode") == [None] * 4 and ours.env_is_wrapped(Monitor) == [False] * 4
    assert ours.get_attr("num_envs", indices=[1, 2]) == [4, 4]
    ours.set_attr("tag", 5)
    assert ours.get_attr("tag", 0) == [5]
    with pytest.raises(ValueError, match="set it for all of them"):
        ours.set_attr("tag", 6, indices=[0])
    assert ours.env_method("render") == [None] * 4
    ours.close()
    assert ours.envs.closed


def test_vec_env_over_a_server():
    theirs = DummyVecEnv([lambda: Monitor(navenv.Env(SAFETY)) for _ in range(4)])
    with navenv.spawn_server(SAFETY, 4, groups=2, autoreset_mode="same-step") as srv:
        ours = navenv.sb3.VecEnv(srv.connect(), unit_actions=False)
        _drive(ours, theirs, 300, seed=8)
        ours.close()


def test_unit_actions_map_onto_the_physical_bounds():
    ours = navenv.sb3.make_vec_env(SAFETY, 2)
    phys = navenv.sb3.make_vec_env(SAFETY, 2, unit_actions=False)
    assert ours.action_space.low.tolist() == [-1, -1] and ours.action_space.high.tolist() == [1, 1]
    ours.seed(1)
    phys.seed(1)
    ours.reset()
    phys.reset()
    low, high = phys.action_space.low, phys.action_space.high
    for u in action_table(50, 2, seed=1) / 4.0:  # within and beyond [-1, 1]
        x = ours.step(u)
        y = phys.step((high + low) / 2 + np.clip(u, -1, 1) * (high - low) / 2)
        assert np.array_equal(x[0], y[0])


def test_refuses_an_env_that_does_not_autoreset_in_the_same_step():
    with pytest.raises(ValueError, match="needs a same-step vector env"):
        navenv.sb3.VecEnv(navenv.make_vec(SAFETY, 2))


def test_ppo_learns_through_it_under_vec_normalize(tmp_path):
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import configure
    torch.set_num_threads(1)
    venv = VecNormalize(VecMonitor(navenv.sb3.make_vec_env(SAFETY, 8, seed=1)), gamma=0.995)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=128, n_epochs=2, gamma=0.995, seed=1,
                policy_kwargs=dict(net_arch=dict(pi=[32, 32], vf=[32, 32])))
    model.set_logger(configure(str(tmp_path), []))  # not SB3's default folder in /tmp
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(3 * 8 * 64)
    assert model.num_timesteps == 3 * 8 * 64
    assert len(model.ep_info_buffer) > 0 and all(np.isfinite(e["r"]) for e in model.ep_info_buffer)
    assert any(not torch.equal(a, b) for a, b in zip(before, model.policy.parameters()))
    assert venv.obs_rms.count > 3 * 8 * 64  # VecNormalize saw every step
    obs = venv.reset()
    assert np.abs(obs).max() <= 10.0
    venv.close()
