"""navenv with the real Gymnasium (../shared/thirdparty: CTest runs this file once per version,
1.0.0 and 1.3.0): the vector env is a gymnasium.vector.VectorEnv that Gymnasium's vector
wrappers take in every autoreset mode they support, the single env passes check_env, the ids
are registered, and Gymnasium's own SyncVectorEnv and AsyncVectorEnv over navenv.Env give the
native vector env's bytes (Gymnasium's semantics is the oracle)."""
import pickle
import warnings

import numpy as np
import pytest

from conftest import SAFETY, SKIP_REASON, action_table, as_bytes, gymnasium_or_skip

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
gym = gymnasium_or_skip()
import navenv  # noqa: E402
from gymnasium.wrappers import vector as W  # noqa: E402

HAVE_MODES = hasattr(gym.vector, "AutoresetMode")  # 1.1 and later; 1.0 is next-step only
MODES = ("next-step", "same-step", "disabled") if HAVE_MODES else ("next-step",)


def test_navenv_sees_this_gymnasium():
    assert navenv.HAVE_GYMNASIUM and navenv.Box is gym.spaces.Box
    envs = navenv.make_vec(SAFETY, 3)
    assert isinstance(envs, gym.vector.VectorEnv) and isinstance(navenv.Env(SAFETY), gym.Env)
    if HAVE_MODES:
        assert navenv.AutoresetMode is gym.vector.AutoresetMode
        assert envs.metadata["autoreset_mode"] is gym.vector.AutoresetMode.NEXT_STEP
    assert envs.unwrapped is envs and envs.render() is None and envs.spec is None
    assert "navenv.VectorEnv(3 envs" in repr(envs)
    envs.reset(seed=3)
    assert envs.np_random_seed == 3 and isinstance(envs.np_random, np.random.Generator)
    envs.close(terminate=True)
    assert envs.closed


def run(env, steps, mode, seed=1):
    """Random actions a little beyond the box; ended envs reset with reset_mask when autoreset is
    disabled. Returns the infos of the steps."""
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(steps):
        n = env.num_envs
        space = env.action_space if env.action_space.is_bounded() else env.unwrapped.action_space
        a = rng.uniform(space.low * 1.1, space.high * 1.1).astype(space.dtype)
        obs, rew, term, trunc, infos = env.step(a)
        assert np.all(np.isfinite(np.asarray(obs))) and np.asarray(rew).shape == (n,)
        out.append((np.asarray(term) | np.asarray(trunc), infos))
        ended = np.asarray(term) | np.asarray(trunc)
        if mode == "disabled" and ended.any():
            env.reset(options={"reset_mask": ended.copy()})
    return out


# The vector wrappers, and the modes Gymnasium lets each run in (its own asserts refuse the
# rest: observation wrappers need next-step or disabled, NormalizeObservation next-step, and
# RescaleObservation a bounded observation space, which navenv gives).
WRAPPERS = {
    "ClipAction": (lambda e: W.ClipAction(e), MODES),
    "RescaleAction": (lambda e: W.RescaleAction(e, -1.0, 1.0), MODES),
    "NormalizeObservation": (lambda e: W.NormalizeObservation(e), ("next-step",) if HAVE_MODES else MODES),
    "NormalizeReward": (lambda e: W.NormalizeReward(e, gamma=0.995), MODES),
    "TransformReward": (lambda e: W.TransformReward(e, lambda r: np.clip(r, -10, 10)), MODES),
    "TransformObservation": (lambda e: W.TransformObservation(e, lambda o: np.clip(o, -10, 10)),
                             ("next-step", "disabled") if HAVE_MODES else MODES),
    "RecordEpisodeStatistics": (lambda e: W.RecordEpisodeStatistics(e), MODES),
    "DictInfoToList": (lambda e: W.DictInfoToList(e), MODES),
    "ClipReward": (lambda e: W.ClipReward(e, -1.0, 1.0), MODES),
    "FlattenObservation": (lambda e: W.FlattenObservation(e), ("next-step", "disabled") if HAVE_MODES else MODES),
    "DtypeObservation": (lambda e: W.DtypeObservation(e, np.float64), ("next-step", "disabled") if HAVE_MODES else MODES),
    "RescaleObservation": (lambda e: W.RescaleObservation(e, -1.0, 1.0),
                           ("next-step", "disabled") if HAVE_MODES else MODES),
}
CASES = [(w, m) for w, (_, modes) in WRAPPERS.items() for m in modes]


@pytest.mark.parametrize("wrapper, mode", CASES)
def test_vector_wrappers(wrapper, mode):
    make, _ = WRAPPERS[wrapper]
    env = make(navenv.make_vec(SAFETY, 8, seed=1, autoreset_mode=mode))
    steps = run(env, 300, mode)
    assert sum(int(e.sum()) for e, _ in steps) > 0  # episodes ended through the wrapper
    if wrapper == "RescaleObservation":
        assert env.observation_space.low.min() == -1 and env.observation_space.high.max() == 1
    env.close()
    assert env.closed


@pytest.mark.skipif(not HAVE_MODES, reason="Gymnasium 1.0 knows only next-step autoreset")
@pytest.mark.parametrize("wrapper, mode", [("NormalizeObservation", "same-step"),
                                           ("NormalizeObservation", "disabled"),
                                           ("TransformObservation", "same-step")])
def test_gymnasium_refuses_what_its_wrappers_do_not_support(wrapper, mode):
    with pytest.raises(AssertionError):
        WRAPPERS[wrapper][0](navenv.make_vec(SAFETY, 2, autoreset_mode=mode))


@pytest.mark.parametrize("mode", [m for m in MODES if m != "same-step"])
def test_record_episode_statistics_agrees_with_the_env(mode):
    env = W.RecordEpisodeStatistics(navenv.make_vec(SAFETY, 8, seed=2, autoreset_mode=mode))
    n = 0
    for ended, infos in run(env, 400, mode, seed=2):
        if not ended.any():
            continue
        # The env's own figures sit beside Gymnasium's "episode", never under its key.
        assert np.array_equal(infos["episode"]["l"][ended], infos["episode_length"][ended])
        assert np.allclose(infos["episode"]["r"][ended], infos["episode_return"][ended], rtol=1e-5, atol=1e-3)
        n += int(ended.sum())
    assert n > 5 and len(env.return_queue) == min(n, 100)


@pytest.mark.skipif(not HAVE_MODES, reason="Gymnasium 1.0 knows only next-step autoreset")
def test_record_episode_statistics_counts_one_step_short_in_same_step_mode():
    # Gymnasium's RecordEpisodeStatistics starts counting an env's episode at the step after
    # its last one ended, which in same-step mode is already the new episode's first step: every
    # episode after an env's first is reported one step short (and its first reward missed).
    env = W.RecordEpisodeStatistics(navenv.make_vec(SAFETY, 8, seed=2, autoreset_mode="same-step"))
    first = np.ones(8, bool)
    short = 0
    for ended, infos in run(env, 400, "same-step", seed=2):
        if ended.any():
            ours = infos["final_info"]["episode_length"]
            theirs = infos["episode"]["l"]
            assert np.array_equal(theirs[ended & first], ours[ended & first])
            assert np.array_equal(theirs[ended & ~first], ours[ended & ~first] - 1)
            short += int((ended & ~first).sum())
            first &= ~ended
    assert short > 0


def test_the_cleanrl_wrapper_stack():
    # CleanRL's ppo_continuous_action.py wraps its envs so; it needs next-step autoreset.
    envs = navenv.make_vec(SAFETY, 8, seed=3)
    envs = W.RecordEpisodeStatistics(envs)
    envs = W.ClipAction(envs)
    envs = W.NormalizeObservation(envs)
    envs = W.TransformObservation(envs, lambda o: np.clip(o, -10, 10))
    envs = W.NormalizeReward(envs, gamma=0.995)
    envs = W.TransformReward(envs, lambda r: np.clip(r, -10, 10))
    steps = run(envs, 300, "next-step")
    assert any("episode" in infos for _, infos in steps)
    obs, _ = envs.reset(seed=1)
    assert np.abs(obs).max() <= 10


def test_dict_info_to_list_gives_each_envs_info():
    env = W.DictInfoToList(navenv.make_vec(SAFETY, 4, seed=1))
    _, infos = env.reset(seed=1)
    assert isinstance(infos, list) and set(infos[0]) == {"task_id"}
    _, _, _, _, infos = env.step(np.zeros((4, 2), np.float32))
    assert set(infos[0]) == set(navenv.INFO_FIELDS)


def _check_env_warnings(env):
    from gymnasium.utils.env_checker import check_env
    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        check_env(env)
    # Left: the recommendation of an action space normalised to [-1, 1] (navenv's is physical),
    # and for an env made without gymnasium.make, that it has no spec to make render modes from.
    return [str(x.message) for x in w if "symmetric and normalized" not in str(x.message)
            and (env.spec is not None or "not having a spec" not in str(x.message))]


@pytest.mark.parametrize("env_id", ["navenv/Safety-v0", "navenv/POLAMP12-v0", "navenv/SafetyDynamic-v0"])
def test_check_env_passes_with_no_warning(env_id):
    env = gym.make(env_id)
    if env_id == "navenv/SafetyDynamic-v0":  # and with the moving obstacles in the observation
        assert _check_env_warnings(gym.make(env_id, config={"episode": {"observe_moving": 3}}).unwrapped) == []
    assert isinstance(env.unwrapped, navenv.Env)
    assert _check_env_warnings(env.unwrapped) == []
    assert _check_env_warnings(navenv.Env(SAFETY, split="val", config={"episode": {"frame_stack": 4}})) == []


def test_registered_ids_and_their_kwargs():
    env = gym.make("navenv/Safety-v0", split="val", seed=3)
    assert env.spec.id == "navenv/Safety-v0" and env.unwrapped.navenv_spec["dataset"]["num_tasks"] == 35
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs)
    p = gym.make("navenv/POLAMP12-v0", config={"episode": {"frame_stack": 2}})
    assert p.observation_space.shape == (98,) and p.unwrapped.navenv_spec["dataset"]["num_tasks"] == 1200
    vec = gym.make_vec("navenv/Safety-v0", num_envs=64)
    assert type(vec) is navenv.VectorEnv and vec.num_envs == 64  # the native one, not a SyncVectorEnv
    assert vec.spec.id == "navenv/Safety-v0" and "navenv/Safety-v0, 64 envs" in repr(vec)
    assert vec.navenv_spec["dataset"]["num_tasks"] == 700
    kw = {"autoreset_mode": gym.vector.AutoresetMode.SAME_STEP} if HAVE_MODES else {}
    v2 = gym.make_vec("navenv/POLAMP12-v0", num_envs=4, split="val", dataset=navenv.dataset_path("polamp12"), **kw)
    assert v2.navenv_spec["split"] == "val" and v2.navenv_spec["dataset"]["num_tasks"] == 240
    if HAVE_MODES:
        assert v2.metadata["autoreset_mode"] is gym.vector.AutoresetMode.SAME_STEP
    sync = gym.make_vec("navenv/Safety-v0", num_envs=2, vectorization_mode="sync")
    assert isinstance(sync, gym.vector.SyncVectorEnv)
    sync.reset(seed=1)
    sync.step(sync.action_space.sample())
    with pytest.raises(ValueError, match="unknown arguments"):
        gym.make_vec("navenv/Safety-v0", num_envs=2, datset="x")


def _compare(a, b, path="", reward=False):
    """a (navenv) equals b (Gymnasium's vector env): same keys, masks, values and dtypes; final_obs
    is navenv's float32 block where Gymnasium has an object array, and the rewards are float32
    where SyncVectorEnv's are float64 (the same values)."""
    if isinstance(b, dict):
        assert set(a) == set(b), (path, sorted(set(a) ^ set(b)))
        for k in b:
            _compare(a[k], b[k], f"{path}/{k}")
        return
    a, b = np.asarray(a), np.asarray(b)
    if b.dtype == object:  # final_obs: rows or None
        assert a.dtype == np.float32
        b = np.stack([np.zeros(a.shape[1:], np.float32) if x is None else x for x in b])
    assert a.shape == b.shape, path
    assert np.array_equal(a.astype(np.float64), b.astype(np.float64)), path
    assert reward or a.dtype == b.dtype, (path, a.dtype, b.dtype)


def _equivalent(native, theirs, mode, steps):
    n = native.num_envs
    rng = np.random.default_rng(5)
    seeds = [int(s) for s in rng.integers(0, 2**63, n)]
    r1, r2 = native.reset(seed=seeds), theirs.reset(seed=seeds)
    _compare(r1[0], r2[0], "obs")
    _compare(r1[1], r2[1], "reset infos")
    ends = 0
    for t in range(steps):
        a = rng.uniform([-5.5, -0.3], [5.5, 0.3], (n, 2)).astype(np.float32)
        x, y = native.step(a), theirs.step(a)
        for k in range(4):
            _compare(x[k], y[k], f"step {t} [{k}]", reward=k == 1)
        _compare(x[4], y[4], f"step {t} infos")
        ended = x[2] | x[3]
        ends += int(ended.sum())
        if mode == "disabled" and ended.any():
            s = [int(v) if e else None for v, e in zip(rng.integers(0, 1000, n), ended)]
            m = {"reset_mask": ended.copy()}
            p1, p2 = native.reset(seed=s, options=dict(m)), theirs.reset(seed=s, options=dict(m))
            _compare(p1[0], p2[0], f"step {t} masked reset obs")
            _compare(p1[1], p2[1], f"step {t} masked reset infos")
    assert ends >= 3  # episodes ended, so the autoreset path was compared too


@pytest.mark.parametrize("mode", MODES)
def test_sync_vector_env_of_single_envs_gives_the_native_bytes(mode):
    kw = {"autoreset_mode": navenv.parse_autoreset_mode(mode)} if HAVE_MODES else {}
    native = navenv.make_vec(SAFETY, 6, autoreset_mode=mode)
    theirs = gym.vector.SyncVectorEnv([lambda: navenv.Env(SAFETY) for _ in range(6)], **kw)
    _equivalent(native, theirs, mode, 1500)


def test_async_vector_env_of_single_envs_gives_the_native_bytes():
    native = navenv.make_vec(SAFETY, 3)
    theirs = gym.vector.AsyncVectorEnv([lambda: navenv.Env(SAFETY) for _ in range(3)])
    try:
        _equivalent(native, theirs, "next-step", 400)
    finally:
        theirs.close()


@pytest.mark.parametrize("mode", MODES)
def test_over_a_server_the_wrappers_see_the_same(mode):
    table = action_table(200, 4, seed=4)
    local = W.RecordEpisodeStatistics(navenv.make_vec(SAFETY, 4, seed=1, autoreset_mode=mode))
    with navenv.spawn_server(SAFETY, 4, groups=2, seed=1, autoreset_mode=mode) as srv, srv.connect() as remote:
        remote = W.RecordEpisodeStatistics(remote)
        assert isinstance(remote.unwrapped, gym.vector.VectorEnv)
        for env in (local, remote):
            env.reset(seed=9)
        for a in table:
            x, y = local.step(a), remote.step(a)
            for d in (x[4], y[4]):  # wall-clock times differ
                d.get("episode", {}).pop("t", None)
            assert as_bytes(x) == as_bytes(y)
            ended = x[2] | x[3]
            if mode == "disabled" and ended.any():
                for env in (local, remote):
                    env.reset(options={"reset_mask": ended.copy()})


def test_pickling_makes_the_env_again():
    import cloudpickle
    vec = gym.make_vec("navenv/Safety-v0", num_envs=3, seed=2)
    for dumps in (pickle.dumps, cloudpickle.dumps):
        again = pickle.loads(dumps(vec))
        assert type(again) is navenv.VectorEnv and again.num_envs == 3
        assert as_bytes(again.reset(seed=1)) == as_bytes(vec.reset(seed=1))
    env = pickle.loads(pickle.dumps(gym.make("navenv/Safety-v0")))
    assert as_bytes(env.reset(seed=4)) == as_bytes(gym.make("navenv/Safety-v0").reset(seed=4))


def test_navenv_clip_action_fast_path_is_numpys_clip():
    # The C++ clip (navenv._env.Clip) of a float32 C-contiguous batch, and numpy's for anything
    # else, give np.minimum(np.maximum(a, low), high) bit for bit: NaN kept, infinities clipped,
    # the dtype numpy gives, always a fresh array.
    import navenv.wrappers
    ours = navenv.wrappers.ClipAction(navenv.make_vec(SAFETY, 5, seed=1))
    low, high = ours.env.action_space.low, ours.env.action_space.high
    a = action_table(1, 5, seed=4)[0] * 3
    a[0] = [np.nan, -np.nan]
    a[1] = [np.inf, -np.inf]
    a[2] = [-0.0, 0.0]
    a[3] = high[3]
    batches = [a, a.astype(np.float64), np.asfortranarray(a), np.repeat(a, 2, axis=1)[:, ::2], a.tolist(),
               a[:1], a.astype(np.float16), a.view(np.ndarray).copy(order="C")]
    for b in batches:
        want = np.minimum(np.maximum(b, low), high)
        got = ours.actions(b)
        assert type(got) is np.ndarray and got.dtype == want.dtype and got.shape == want.shape
        assert got.tobytes() == want.tobytes()
        assert not isinstance(b, np.ndarray) or not np.shares_memory(got, b)


def test_navenv_clip_action_is_gymnasiums_in_one_call():
    import navenv.wrappers
    theirs = W.ClipAction(navenv.make_vec(SAFETY, 6, seed=1))
    ours = navenv.wrappers.ClipAction(navenv.make_vec(SAFETY, 6, seed=1))
    assert ours.action_space == theirs.action_space and ours.single_action_space == theirs.single_action_space
    assert as_bytes(ours.reset(seed=2)) == as_bytes(theirs.reset(seed=2))
    for a in action_table(300, 6, seed=3) * 3:  # far beyond the bounds
        assert np.array_equal(ours.actions(a), theirs.actions(a))
        assert as_bytes(ours.step(a)) == as_bytes(theirs.step(a))
