"""Tests of navenv.agent (python/src/agent_module.cpp, python/navenv/agent.py): the agent configs,
metrics.csv rows and policy files through the C++ code navenv-train and navenv-eval use."""
import json
import math
import os

import numpy as np
import pytest

from conftest import SKIP_REASON, SOURCE_DIR

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv.agent as agent  # noqa: E402

ROOT = SOURCE_DIR
PPO = os.path.join(ROOT, "agent", "configs", "ppo.json")
SHIPPED = os.path.join(ROOT, "agent", "policies", "ppo-safety.json")


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


# ---- configs ---------------------------------------------------------------------------------

def test_load_config_fills_defaults_and_the_env_object():
    cfg, env = agent.load_config(PPO)
    assert cfg["lagrangian"] == "none" and cfg["num_envs"] == 64 and cfg["actor_hidden"] == [64, 64]
    assert cfg["pid_kp"] == 0.1  # not in ppo.json: the C++ default
    assert "env" not in cfg
    assert env["episode"]["max_episode_steps"] > 0  # the env config's defaults, resolved


def test_load_config_overrides_are_validated(tmp_path):
    cfg, _ = agent.load_config(PPO, seed=7, total_steps=1000)
    assert (cfg["seed"], cfg["total_steps"]) == (7, 1000)
    with pytest.raises(ValueError, match="command line: total_steps: must be > 0"):
        agent.load_config(PPO, total_steps=0)


def test_an_unknown_key_names_the_file_and_the_key(tmp_path):
    p = write(tmp_path, "typo.json", '{"learning_rat": 0.001}')
    with pytest.raises(ValueError, match=r"typo\.json.*learning_rat.*unknown key"):
        agent.load_config(p)


def test_an_unknown_env_key_names_the_file_and_the_key(tmp_path):
    p = write(tmp_path, "envtypo.json", '{"env": {"reward": {"w_gaol": 1}}}')
    with pytest.raises(ValueError, match=r"envtypo\.json: env.*w_gaol"):
        agent.load_config(p)


def test_a_bad_value_names_the_key(tmp_path):
    p = write(tmp_path, "bad.json", '{"gamma": 2}')
    with pytest.raises(ValueError, match=r"bad\.json: gamma: must be in \(0, 1\]"):
        agent.load_config(p)
    p = write(tmp_path, "type.json", '{"num_envs": "many"}')
    with pytest.raises(ValueError, match=r"type\.json: num_envs: expected an integer"):
        agent.load_config(p)


@pytest.mark.parametrize("text,what", [(None, "cannot open"), ("{nope", "invalid JSON"),
                                       ("[1, 2]", "expected a JSON object")])
def test_a_bad_file_is_named(tmp_path, text, what):
    p = str(tmp_path / "c.json") if text is None else write(tmp_path, "c.json", text)
    with pytest.raises(ValueError, match=r"c\.json.*" + what):
        agent.load_config(p)


def test_resolve_config_refuses_unknown_keys():
    with pytest.raises(ValueError, match="mine: foo: unknown key"):
        agent.resolve_config({"foo": 1}, "mine")
    assert agent.resolve_config({})["gamma"] == 0.995


# ---- metrics.csv -----------------------------------------------------------------------------

def row(**over):
    r = {c.name: (0 if c.kind == "integer" else 0.0) for c in agent.METRICS_COLUMNS}
    r.update(over)
    return r


def test_metrics_columns_are_the_cpp_table():
    names = [c.name for c in agent.METRICS_COLUMNS]
    assert agent.metrics_csv_header() == ",".join(names)
    assert names[:3] == ["iteration", "env_steps", "wall_time_s"] and "update_samples_per_s" in names
    timing = {c.name for c in agent.METRICS_COLUMNS if c.timing}
    assert "wall_time_s" in timing and "success_rate" not in timing


def test_a_metrics_row_has_the_cpp_printf_formats():
    line = agent.metrics_csv_row(row(iteration=3, env_steps=49152, wall_time_s=1.23456, success_rate=math.nan,
                                     learning_rate=0.0003, **{"lambda": 0.5}))
    cells = dict(zip(agent.metrics_csv_header().split(","), line.split(",")))
    assert cells["iteration"] == "3" and cells["env_steps"] == "49152"
    assert cells["wall_time_s"] == "1.235"  # %.3f
    assert cells["success_rate"] == "nan"  # as navenv-train writes an iteration without episodes
    assert cells["learning_rate"] == "3.000e-04"  # %.3e
    assert cells["lambda"] == "0.500000"  # %.6f
    assert agent.metrics_csv_row(row(episodes=np.int64(5))).split(",")[7] == "5"  # numpy integers


def test_a_metrics_row_refuses_missing_unknown_and_mistyped_columns():
    r = row()
    del r["entropy"]
    with pytest.raises(ValueError, match="missing column 'entropy'"):
        agent.metrics_csv_row(r)
    with pytest.raises(ValueError, match="unknown column 'entropie'"):
        agent.metrics_csv_row(row(entropie=1.0))
    with pytest.raises(ValueError, match="column 'episodes': expected an integer"):
        agent.metrics_csv_row(row(episodes=2.5))


def test_metrics_writer_writes_the_header_and_rows(tmp_path):
    p = tmp_path / "metrics.csv"
    with agent.MetricsWriter(str(p)) as w:
        w.write(row(iteration=1))
        with pytest.raises(ValueError):
            w.write({"iteration": 2})  # refused before anything is written
    lines = p.read_text().splitlines()
    assert lines[0] == agent.metrics_csv_header() and len(lines) == 2 and lines[1].startswith("1,")


def test_metrics_writer_takes_back_a_row_and_resumes_at_an_iteration(tmp_path):
    p = tmp_path / "metrics.csv"
    with agent.MetricsWriter(p) as w:
        for i in (1, 2, 3):
            w.write(row(iteration=i))
        w.retract()  # iteration 3's checkpoint could not be written
        w.retract()  # only the last row can be taken back
    assert [x.split(",")[0] for x in p.read_text().splitlines()[1:]] == ["1", "2"]
    with open(p, "a") as f:
        f.write(agent.metrics_csv_row(row(iteration=3)) + "\n4,1.0")  # a row without checkpoint, a cut one
    with agent.MetricsWriter(p, resume_iteration=2) as w:
        w.write(row(iteration=3))
    assert [x.split(",")[0] for x in p.read_text().splitlines()[1:]] == ["1", "2", "3"]


# ---- policy files ----------------------------------------------------------------------------

def test_rewriting_the_shipped_policy_gives_its_bytes(tmp_path):
    """write_policy(read_policy(f)) == f: the writer is the layout navenv-train writes."""
    p = agent.read_policy(SHIPPED)
    out = str(tmp_path / "again.json")
    agent.write_policy(out, config=p.config, layers=p.layers(), log_std=p.log_std, obs_mean=p.obs_mean,
                       obs_var=p.obs_var, obs_count=p.obs_count, act_low=p.act_low, act_high=p.act_high,
                       global_step=p.global_step, iteration=p.iteration, meta=p.meta)
    with open(SHIPPED, "rb") as a, open(out, "rb") as b:
        assert a.read() == b.read()


# Each committed policy and the config file that docs/results.md trains it with.
SHIPPED_CONFIGS = [("ppo-safety", "ppo"), ("lppo-safety", "lppo"), ("ppo-safety-torch", "ppo"),
                   ("ppo-polamp12", "ppo-polamp12"), ("lppo-polamp12", "lppo-polamp12"),
                   ("ppo-safety-polamp", "ppo-polamp"), ("lppo-safety-polamp", "lppo-polamp")]


@pytest.mark.parametrize("policy,config", SHIPPED_CONFIGS)
def test_a_shipped_policy_was_trained_with_its_config_file(policy, config, tmp_path):
    """The config record in the policy is the file's: training from the file reproduces it.
    update_threads is left out: the bytes do not depend on it (tests/agent/learner.test.cpp).
    The env record is compared resolved: keys added since (defaults) are not a difference."""
    with open(os.path.join(ROOT, "agent", "policies", policy + ".json")) as f:
        p = json.load(f)
    want, env = agent.load_config(os.path.join(ROOT, "agent", "configs", config + ".json"))
    got = dict(p["config"])
    got.pop("update_threads")
    want.pop("update_threads")
    assert got == want
    stored = tmp_path / "stored.json"
    stored.write_text(json.dumps({"env": p["meta"]["env_config"]}))
    assert agent.load_config(stored)[1] == env


def small_policy(rng, obs_dim=5, hidden=(4, 3), act_dim=2):
    sizes = [obs_dim, *hidden, act_dim]
    layers = [(rng.normal(size=(sizes[k + 1], sizes[k])).astype(np.float32),
               rng.normal(size=sizes[k + 1]).astype(np.float32)) for k in range(len(sizes) - 1)]
    cfg = agent.resolve_config({"actor_hidden": list(hidden), "obs_clip": 3.0})
    return dict(config=cfg, layers=layers, log_std=np.array([-0.5, 0.1], np.float32),
                obs_mean=rng.normal(size=obs_dim), obs_var=rng.uniform(0.5, 2, size=obs_dim), obs_count=77.0,
                act_low=np.array([-5, -0.25], np.float32), act_high=np.array([5, 0.25], np.float32),
                global_step=1234, iteration=3, meta={"dataset": "x.json"})


def reference_act_mean(kw, obs):
    """The policy by hand: normalise, clip, tanh MLP, clip to [-1, 1], affine map."""
    z = np.clip((obs - kw["obs_mean"]) / np.sqrt(kw["obs_var"] + 1e-8), -3.0, 3.0)
    h = z
    for k, (w, b) in enumerate(kw["layers"]):
        h = h @ w.T.astype(np.float64) + b
        if k < len(kw["layers"]) - 1:
            h = np.tanh(h)
    u = np.clip(h, -1, 1)
    return kw["act_low"] + 0.5 * (u + 1) * (kw["act_high"] - kw["act_low"])


def test_a_written_policy_reads_back_with_its_actions(tmp_path):
    rng = np.random.default_rng(1)
    kw = small_policy(rng)
    path = str(tmp_path / "p.json")
    agent.write_policy(path, **kw)
    p = agent.read_policy(path)
    assert (p.obs_dim, p.act_dim, p.global_step, p.iteration) == (5, 2, 1234, 3)
    assert p.meta == {"dataset": "x.json"} and p.config["actor_hidden"] == [4, 3]
    for (w, b), (w2, b2) in zip(kw["layers"], p.layers()):
        assert np.array_equal(w, w2) and np.array_equal(b, b2)
    assert np.array_equal(p.obs_mean, kw["obs_mean"]) and p.obs_count == 77.0
    obs = rng.normal(size=(300, 5)).astype(np.float32) * 3  # more than one C++ batch of 256
    # float32 in C++ against float64 here: 1e-4 (the range of a is 10).
    np.testing.assert_allclose(p.act_mean(obs), reference_act_mean(kw, obs), atol=1e-4)


@pytest.mark.parametrize("change,what", [
    (lambda kw: kw["layers"].pop(), "2 layers, but config.actor_hidden has 2 hidden layers"),
    (lambda kw: kw.update(layers=[(w.T, b) for w, b in kw["layers"]]), "layer 0 weight: expected shape"),
    (lambda kw: kw.update(log_std=np.zeros(3)), "log_std: expected shape"),
    (lambda kw: kw.update(obs_var=np.ones(4)), "obs_var: expected shape"),
    (lambda kw: kw.update(act_low=np.array([5, 0.25])), "low >= high"),
    (lambda kw: kw["layers"][1][0].__setitem__((0, 0), np.nan), "actor parameter .* non-finite"),
    (lambda kw: kw.update(obs_var=-np.ones(5)), "obs_rms.var: expected finite values >= 0"),
    (lambda kw: kw["config"].update(gamma=3), "gamma"),
])
def test_write_policy_refuses_bad_parts_and_writes_nothing(tmp_path, change, what):
    kw = small_policy(np.random.default_rng(2))
    change(kw)
    path = tmp_path / "p.json"
    with pytest.raises(ValueError, match=what):
        agent.write_policy(str(path), **kw)
    assert not path.exists()


def test_read_policy_refuses_a_bad_file(tmp_path):
    with pytest.raises(ValueError, match="not a navenv agent checkpoint"):
        agent.read_policy(write(tmp_path, "x.json", "{}"))
    j = json.load(open(SHIPPED))
    j["actor"]["params"] = j["actor"]["params"][:-8]
    with pytest.raises(ValueError, match="actor.params"):
        agent.read_policy(write(tmp_path, "cut.json", json.dumps(j)))
    with pytest.raises(ValueError, match="act_mean: expected observations of shape"):
        agent.read_policy(SHIPPED).act_mean(np.zeros((2, 3), np.float32))


def test_the_shipped_policy_acts_like_its_parts():
    p = agent.read_policy(SHIPPED)
    kw = dict(layers=p.layers(), obs_mean=p.obs_mean, obs_var=p.obs_var, act_low=p.act_low, act_high=p.act_high)
    obs = np.random.default_rng(3).normal(p.obs_mean, np.sqrt(p.obs_var), size=(50, p.obs_dim)).astype(np.float32)
    z = np.clip((obs - kw["obs_mean"]) / np.sqrt(kw["obs_var"] + 1e-8), -p.config["obs_clip"], p.config["obs_clip"])
    h = z
    for k, (w, b) in enumerate(kw["layers"]):
        h = h @ w.T.astype(np.float64) + b
        h = np.tanh(h) if k < len(kw["layers"]) - 1 else h
    want = kw["act_low"] + 0.5 * (np.clip(h, -1, 1) + 1) * (kw["act_high"] - kw["act_low"])
    np.testing.assert_allclose(p.act_mean(obs), want, atol=1e-4)


def test_the_cpp_learner_refuses_calls_out_of_order_and_wrong_shapes():
    cfg = dict(num_envs=2, rollout_steps=2, num_minibatches=1, actor_hidden=[4], critic_hidden=[4], total_steps=100)
    learner = agent.Learner(cfg, 3, [-1.0], [1.0])
    obs, zero = np.zeros((2, 3), np.float32), np.zeros(2)
    with pytest.raises(ValueError, match=r"act: obs: expected shape \(2, 3\), got \(3, 3\)"):
        learner.act(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="record: no act before it"):
        learner.record(zero, zero, zero, zero, obs)
    learner.act(obs)
    with pytest.raises(ValueError, match="act: called twice without record"):
        learner.act(obs)
    with pytest.raises(ValueError, match=r"record: reward: expected shape \(2,\)"):
        learner.record(np.zeros(3), zero, zero, zero, obs)
    learner.record(zero, zero, zero, zero, obs)
    with pytest.raises(ValueError, match=r"bootstrap: expected once, after rollout_steps \(2\) .* 1 so far"):
        learner.bootstrap(obs)
    learner.act(obs)
    learner.record(zero, zero, zero, zero, obs)
    with pytest.raises(ValueError, match="act: the rollout is full"):
        learner.act(obs)
    with pytest.raises(ValueError, match="update: the rollout is not complete"):
        learner.update()
    learner.bootstrap(obs)
    assert learner.update()["epochs"] == 10 and learner.iteration == 1 and learner.global_step == 4
    learner.act(obs)  # the next rollout
    with pytest.raises(ValueError, match="layers: expected 'actor', 'critic' or 'cost_critic', got 'x'"):
        learner.layers("x")
    with pytest.raises(ValueError, match="action bounds of different sizes"):
        agent.Learner(cfg, 3, [-1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"gamma: must be in \(0, 1\]"):
        agent.Learner(dict(cfg, gamma=2.0), 3, [-1.0], [1.0])
