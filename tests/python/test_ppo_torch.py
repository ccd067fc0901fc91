"""Tests of learners/ppo_torch.py: its pure functions against hand-computed values and the C++
(navenv._agent's references), learning a synthetic task, determinism, and the exported policy as
navenv-eval and the C++ loader read it (same actions as in PyTorch)."""
import csv
import glob
import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import BIN_DIR, SKIP_REASON, SOURCE_DIR

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
torch = pytest.importorskip("torch", reason="python3-torch is not installed (scripts/bootstrap.sh installs it)")
import navenv  # noqa: E402
import navenv.agent  # noqa: E402
from navenv import _agent  # noqa: E402

ROOT = SOURCE_DIR
sys.path.insert(0, os.path.join(ROOT, "learners"))
import ppo_torch  # noqa: E402

torch.set_num_threads(1)


def cpp_config(**over):
    return navenv.agent.resolve_config(over)


# ---- GAE -------------------------------------------------------------------------------------

def gae(T, n, r, v, fv, term, trunc, gamma=0.9, lam=0.8):
    shape = (T, n)
    return ppo_torch.compute_gae(np.array(r, np.float32).reshape(shape), np.array(v, np.float32).reshape(T + 1, n),
                                 np.array(fv, np.float32).reshape(shape), np.array(term, bool).reshape(shape),
                                 np.array(trunc, bool).reshape(shape), gamma, lam)


def test_gae_of_a_running_episode_bootstraps_from_the_last_value():
    # The cases of tests/agent/gae.test.cpp: delta = 1.4, 2.35, 3.3; gamma * lambda = 0.72.
    adv, ret = gae(3, 1, [1, 2, 3], [0.5, 1.0, 1.5, 2.0], [0, 0, 0], [0, 0, 0], [0, 0, 0])
    np.testing.assert_allclose(adv[:, 0], [4.80272, 4.726, 3.3], rtol=1e-6)
    np.testing.assert_allclose(ret[:, 0], [5.30272, 5.726, 4.8], rtol=1e-6)


def test_gae_does_not_bootstrap_a_terminated_episode():
    adv, _ = gae(3, 1, [1, 2, 3], [0.5, 1.0, 1.5, 2.0], [0, 99, 0], [0, 1, 0], [0, 0, 0])
    np.testing.assert_allclose(adv[:, 0], [1.4 + 0.72, 1.0, 3.3], rtol=1e-6)
    both, _ = gae(3, 1, [1, 2, 3], [0.5, 1.0, 1.5, 2.0], [0, 99, 0], [0, 1, 0], [0, 1, 0])
    assert both[1, 0] == pytest.approx(1.0)  # terminated and truncated counts as terminated


def test_gae_bootstraps_a_truncated_episode_from_its_final_observation():
    adv, ret = gae(3, 1, [1, 2, 3], [0.5, 1.0, 1.5, 2.0], [0, 10, 0], [0, 0, 0], [0, 1, 0])
    np.testing.assert_allclose(adv[:, 0], [1.4 + 7.2, 10.0, 3.3], rtol=1e-6)
    assert ret[1, 0] == pytest.approx(11.0)


def test_gae_is_the_cpp_gae_bit_for_bit():
    rng = np.random.default_rng(4)
    T, N = 40, 6
    r = rng.normal(size=(T, N)).astype(np.float32)
    v = rng.normal(size=(T + 1, N)).astype(np.float32)
    fv = rng.normal(size=(T, N)).astype(np.float32)
    term, trunc = rng.random((T, N)) < 0.1, rng.random((T, N)) < 0.1
    adv, ret = ppo_torch.compute_gae(r, v, fv, term, trunc, 0.995, 0.95)
    cadv, cret = _agent.compute_gae(r, v, fv, term, trunc, 0.995, 0.95)
    assert np.array_equal(adv, cadv) and np.array_equal(ret, cret)


# ---- losses ----------------------------------------------------------------------------------

def test_the_policy_loss_by_hand():
    # Ratios 1.1 (inside the clip, advantage 1) and 1.5 (outside, advantage -1: the unclipped
    # term is the minimum, so it is not flattened).
    mean = torch.zeros(2, 1, requires_grad=True)
    log_std = torch.zeros(1)
    actions = torch.tensor([[0.1], [-0.2]])
    logp = ppo_torch.gaussian_log_prob(torch, mean, log_std, actions).detach()
    old = logp - torch.log(torch.tensor([1.1, 1.5]))
    loss, st = ppo_torch.ppo_policy_loss(torch, mean, log_std, actions, old, torch.tensor([1.0, -1.0]), 0.2, 0.01)
    h = 0.5 + 0.5 * math.log(2 * math.pi)
    assert st["pg_loss"] == pytest.approx(-(1.1 - 1.5) / 2, rel=1e-6)
    assert st["entropy"] == pytest.approx(h, rel=1e-6)
    assert loss.item() == pytest.approx(0.2 - 0.01 * h, rel=1e-5)
    assert st["approx_kl"] == pytest.approx(((0.1 - math.log(1.1)) + (0.5 - math.log(1.5))) / 2, rel=1e-4)
    assert st["clipfrac"] == 0.5
    loss.backward()
    # d(-r A / 2)/dmean = -(r A / 2) (a - mean) / std^2
    np.testing.assert_allclose(mean.grad[:, 0].numpy(), [-1.1 * 0.1 / 2, -1.5 * 0.2 / 2], rtol=1e-5)


def test_a_clipped_ratio_has_no_policy_gradient():
    mean = torch.zeros(1, 1, requires_grad=True)
    actions = torch.tensor([[0.3]])
    logp = ppo_torch.gaussian_log_prob(torch, mean, torch.zeros(1), actions).detach()
    loss, _ = ppo_torch.ppo_policy_loss(torch, mean, torch.zeros(1), actions, logp - math.log(1.5),
                                        torch.tensor([1.0]), 0.2, 0.0)
    loss.backward()
    assert mean.grad.item() == 0.0


def test_the_value_loss_by_hand():
    v, old, ret = torch.tensor([1.0, 2.0]), torch.tensor([1.5, 1.5]), torch.tensor([0.0, 4.0])
    assert ppo_torch.value_loss(torch, v, old, ret, False, 0.2).item() == pytest.approx(0.5 * (1 + 4) / 2)
    # clipped values 1.3 and 1.7: errors 1.69 and 5.29 are the larger ones
    assert ppo_torch.value_loss(torch, v, old, ret, True, 0.2).item() == pytest.approx(0.5 * (1.69 + 5.29) / 2)


def test_standardize_uses_the_unbiased_std():
    np.testing.assert_allclose(ppo_torch.standardize(torch.tensor([1.0, 2.0, 3.0])).numpy(), [-1, 0, 1], rtol=1e-6)
    np.testing.assert_allclose(ppo_torch.standardize(torch.tensor([1.0, 2.0, 6.0]), False).numpy(), [-2, -1, 3])


def test_explained_variance():
    assert ppo_torch.explained_variance([1, 2, 3], [1, 2, 3]) == 1.0
    assert ppo_torch.explained_variance([0, 0, 0], [1, 2, 3]) == pytest.approx(0.0)
    assert ppo_torch.explained_variance([0, 0], [5, 5]) == 0.0


# ---- normalisers -----------------------------------------------------------------------------

def test_the_normaliser_merge_by_hand():
    r = ppo_torch.RunningMeanStd(1)
    r.update(np.array([[1.0], [3.0]]))
    tot = 2.0001
    m2 = 1e-4 + 2.0 + 4.0 * 1e-4 * 2 / tot  # var * count + batch M2 + delta^2 count n / tot
    assert r.count == pytest.approx(tot)
    assert r.mean[0] == pytest.approx(4.0 / tot)
    assert r.var[0] == pytest.approx(m2 / tot)


def test_the_normaliser_is_the_cpp_one():
    rng = np.random.default_rng(5)
    batches = [rng.normal(3, 2, size=(n, 4)).astype(np.float32) for n in (1, 7, 64, 3)]
    r = ppo_torch.RunningMeanStd(4)
    for b in batches:
        r.update(b)
    count, mean, var = _agent.running_moments(batches)
    assert r.count == count
    np.testing.assert_allclose(r.mean, mean, rtol=1e-12)
    np.testing.assert_allclose(r.var, var, rtol=1e-12)


def test_observations_are_normalised_and_clipped():
    n = ppo_torch.ObsNormalizer(2, True, 2.0)
    n.rms.mean, n.rms.var = np.array([1.0, 0.0]), np.array([4.0, 1.0])
    np.testing.assert_allclose(n.normalize(np.array([[3.0, 5.0]])), [[1.0, 2.0]], rtol=1e-6)
    off = ppo_torch.ObsNormalizer(2, False)
    assert np.array_equal(off.normalize(np.array([[3.0, 5.0]])), [[3.0, 5.0]])


def test_the_reward_scaler_resets_the_return_where_an_episode_ended():
    s = ppo_torch.RewardScaler(1, True, 0.5, 10.0)
    assert s.scale([2.0], [False])[0] == 10.0  # 2 / sqrt(5e-4): clipped
    assert s.returns[0] == 2.0
    s.scale([2.0], [True])
    assert s.returns[0] == 0.0  # 0.5 * 2 + 2 = 3 was merged, then reset
    s.scale([2.0], [False])
    assert s.returns[0] == 2.0


# ---- the multiplier --------------------------------------------------------------------------

@pytest.mark.parametrize("rule", ["gradient", "pid"])
def test_the_multiplier_is_the_cpp_one(rule):
    cfg = cpp_config(lagrangian=rule, cost_limit=20.0, lambda_lr=0.05, pid_d_delay=3, lambda_max=2.0)
    costs = [30.0, 35.0, 25.0, 18.0, 40.0, 60.0, 10.0, 5.0, 22.0, 50.0, 80.0, 0.0]
    g = ppo_torch.Lagrange(cfg)
    assert [g.update(c) for c in costs] == _agent.lagrange_trace(json.dumps(cfg), costs)
    assert ppo_torch.Lagrange(cpp_config()).update(99.0) == 0.0  # PPO: held at 0


# ---- the learner on a synthetic task ---------------------------------------------------------

class SyntheticEnv:
    """tests/agent/synthetic.hpp in numpy: obs [t, 1, noise] with t ~ U[-1, 1]; the action
    a in [-2, 2] earns -|a - 1.5 t| and costs max(0, a); episodes are truncated after 5 steps."""

    def __init__(self, n, seed):
        self.rng = np.random.default_rng(seed)
        self.n, self.len = n, np.zeros(n, int)
        self.obs = self.draw(n)
        self.costs = []
        self.acc = np.zeros(n)

    def draw(self, k):
        t = self.rng.uniform(-1, 1, k)
        return np.stack([t, np.ones(k), 0.1 * self.rng.normal(size=k)], 1).astype(np.float32)

    def step(self, a):
        a = a[:, 0]
        t = self.obs[:, 0]
        reward = -np.abs(a - 1.5 * t).astype(np.float32)
        cost = np.maximum(0.0, a).astype(np.float32)
        self.len += 1
        self.acc += cost
        trunc = self.len == 5
        final = self.draw(self.n)  # the final observation of the truncated ones
        self.costs += list(self.acc[trunc])
        self.acc[trunc] = 0
        self.len[trunc] = 0
        self.obs = self.draw(self.n)
        return reward, cost, np.zeros(self.n, bool), trunc, final


SYNTHETIC = dict(num_envs=8, groups=2, rollout_steps=32, num_minibatches=4, update_epochs=10, learning_rate=3e-3,
                 total_steps=256 * 20, actor_hidden=[16], critic_hidden=[16], init_log_std=0.0, gamma=0.99,
                 ent_coef=0.0)


def iterate(learner, env):
    env.costs = []
    for _ in range(learner.T):
        actions = learner.act_step(env.obs)
        reward, cost, term, trunc, final = env.step(actions)
        learner.record(reward, cost, term, trunc, final)
    learner.bootstrap(env.obs)
    return learner.update(float(np.mean(env.costs)) if env.costs else None)


def evaluate(learner):
    t = np.random.default_rng(999).uniform(-1, 1, 200)
    a = learner.act_mean(np.stack([t, np.ones(200), np.zeros(200)], 1).astype(np.float32))[:, 0]
    return float(np.mean(np.abs(a - 1.5 * t))), float(np.mean(np.maximum(0, a)))


def train(cfg, seed=2):
    torch.manual_seed(cfg["seed"])
    learner = ppo_torch.Learner(torch, cfg, 3, [-2.0], [2.0])
    env = SyntheticEnv(cfg["num_envs"], seed)
    while learner.global_step < cfg["total_steps"]:
        iterate(learner, env)
    return learner


def test_the_init_is_orthogonal_with_the_cpp_gains():
    torch.manual_seed(1)
    ag = ppo_torch.Learner(torch, cpp_config(), 49, [-5.0, -0.26], [5.0, 0.26]).agent
    w = ag.actor_mean[0].weight.detach().double()  # 64 x 49: orthonormal columns times sqrt 2
    np.testing.assert_allclose((w.T @ w).numpy(), 2 * np.eye(49), atol=1e-5)
    out = ag.actor_mean[-1].weight.detach().double()  # 2 x 64: orthonormal rows times 0.01
    np.testing.assert_allclose((out @ out.T).numpy(), 1e-4 * np.eye(2), atol=1e-9)
    assert isinstance(ag.actor_mean[1], torch.nn.Tanh)
    assert all(float(abs(m.bias).max()) == 0 for m in ag.critic if isinstance(m, torch.nn.Linear))
    assert ag.actor_logstd.tolist() == [0.0, 0.0]


def test_ppo_learns_the_synthetic_task(tmp_path):
    cfg = cpp_config(**SYNTHETIC)
    torch.manual_seed(cfg["seed"])
    before = evaluate(ppo_torch.Learner(torch, cfg, 3, [-2.0], [2.0]))[0]
    learner = train(cfg)
    after = evaluate(learner)[0]
    # As tests/agent/learner.test.cpp (60 iterations there, 20 here): mean |a - 1.5 t| from about
    # 0.75 to below 0.15.
    assert before > 0.5 and after < 0.15, (before, after)
    assert learner.lagrange.value == 0.0

    # The exported policy, read by the C++ loader, takes the same actions as the torch policy.
    path = str(tmp_path / "policy.json")
    learner.save_policy(navenv, path, {"dataset": "synthetic"})
    p = navenv.agent.read_policy(path)
    assert p.global_step == learner.global_step and p.iteration == 20
    obs = np.random.default_rng(6).normal(size=(500, 3)).astype(np.float32)
    # float32 in both; tanh and the summation order differ: 1e-5 of the action range of 4.
    np.testing.assert_allclose(p.act_mean(obs), learner.act_mean(obs), atol=4e-5)


@pytest.mark.parametrize("rho", [0.0, 0.9])
def test_noise_correlation_makes_the_noise_ar1_within_an_episode(rho):
    """As tests/agent/learner.test.cpp: e = (u - mean) / std per step, with the 5-step episodes."""
    cfg = cpp_config(**dict(SYNTHETIC, rollout_steps=600, init_log_std=-3.0, noise_correlation=rho))
    torch.manual_seed(1)
    learner = ppo_torch.Learner(torch, cfg, 3, [-2.0], [2.0])
    env = SyntheticEnv(cfg["num_envs"], 5)
    for _ in range(learner.T):
        reward, cost, term, trunc, final = env.step(learner.act_step(env.obs))
        learner.record(reward, cost, term, trunc, final)
    with torch.no_grad():
        mean = learner.agent.actor_mean(torch.from_numpy(learner.obs)).numpy()
    e = ((learner.act - mean) / math.exp(-3.0))[:, :, 0]  # (T, N)
    within = (np.arange(learner.T - 1) + 1) % 5 != 0
    x, y = e[:-1], e[1:]

    def corr(m):
        return float(np.sum(x[m] * y[m]) / math.sqrt(np.sum(x[m] ** 2) * np.sum(y[m] ** 2)))

    assert abs(corr(within) - rho) < 0.05
    assert abs(corr(~within)) < 0.1  # a new episode starts afresh
    assert abs(float(np.mean(e ** 2)) - 1.0) < 0.1


def test_lppo_lowers_the_cost_below_ppo():
    ppo = train(cpp_config(**SYNTHETIC))
    lppo = train(cpp_config(**SYNTHETIC, lagrangian="pid", cost_limit=0.5, pid_ki=0.05))
    assert lppo.lagrange.value > 0
    assert evaluate(lppo)[1] < 0.7 * evaluate(ppo)[1], (evaluate(lppo), evaluate(ppo))


def test_the_same_seed_gives_the_same_weights():
    cfg = cpp_config(**dict(SYNTHETIC, total_steps=256 * 3))
    a, b = train(cfg), train(cfg)
    for x, y in zip(a.agent.parameters(), b.agent.parameters()):
        assert torch.equal(x, y)
    c = train(cpp_config(**dict(SYNTHETIC, total_steps=256 * 3, seed=2)))
    assert not torch.equal(a.agent.actor_mean[0].weight, c.agent.actor_mean[0].weight)


# ---- the program end to end (navenv's envs) --------------------------------------------------

TINY = dict(num_envs=4, groups=2, rollout_steps=16, num_minibatches=2, update_epochs=2, total_steps=128,
            actor_hidden=[8], critic_hidden=[8], checkpoint_every=1)


def run_main(tmp_path, *extra, config=None):
    cfg = tmp_path / "tiny.json"
    cfg.write_text(json.dumps(config or dict(TINY, env={})))
    out = str(tmp_path / "run")
    args = ["--config", str(cfg), "--dataset", os.path.join(ROOT, "datasets", "safety.json"), "--out", out,
            "--quiet", "--threads", "1", *extra]
    return ppo_torch.main(args), out


def test_a_run_in_process_writes_navenv_trains_files(tmp_path):
    status, out = run_main(tmp_path, "--in-process")
    assert status == 0
    with open(os.path.join(out, "metrics.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    with open(os.path.join(out, "metrics.csv")) as f:
        assert f.readline().strip() == navenv.agent.metrics_csv_header()
    assert [r["iteration"] for r in rows] == ["1", "2"] and rows[1]["env_steps"] == "128"
    assert sorted(os.listdir(os.path.join(out, "checkpoints"))) == ["iter_000001.json", "iter_000002.json"]
    conf = json.load(open(os.path.join(out, "config.json")))
    assert conf["backend"] == "in-process" and conf["agent"]["num_envs"] == 4
    p = navenv.agent.read_policy(os.path.join(out, "policy.json"))
    assert (p.iteration, p.global_step) == (2, 128) and "env_config" in p.meta
    # The same --out again is refused, as navenv-train refuses it.
    assert run_main(tmp_path, "--in-process")[0] == 1
    assert run_main(tmp_path, "--in-process", "--overwrite")[0] == 0


def test_a_run_folder_in_use_is_refused_naming_its_holder(tmp_path, capsys):
    """navenv-train's lock: another holder (here this process, through a second lock) refuses the
    run, with --overwrite too, and nothing in the folder changes."""
    out = tmp_path / "run"
    lock = navenv.agent.RunLock(out)
    try:
        for extra in ((), ("--overwrite",)):
            assert run_main(tmp_path, "--in-process", *extra)[0] == 1
            err = capsys.readouterr().err
            assert f"ppo_torch.py: error: --out {out} is in use by another trainer (pid {os.getpid()} on host " in err
        assert os.listdir(out) == [".navenv-lock"]
    finally:
        lock.release()
    assert run_main(tmp_path, "--in-process")[0] == 0  # released: the run goes ahead


def test_a_policy_that_cannot_be_saved_takes_its_metrics_row_back(tmp_path, monkeypatch, capsys):
    """A full disk at iteration 2: metrics.csv keeps iteration 1, as policy.json does."""
    save = ppo_torch.Learner.save_policy

    def failing(self, navenv_, path, meta):
        if self.iteration == 2 and path.endswith("policy.json"):
            raise OSError(28, "No space left on device", path)
        save(self, navenv_, path, meta)

    monkeypatch.setattr(ppo_torch.Learner, "save_policy", failing)
    status, out = run_main(tmp_path, "--in-process", config=dict(TINY, total_steps=256, env={}))
    assert status == 1
    assert "policy.json and metrics.csv keep iteration 1" in capsys.readouterr().err
    with open(os.path.join(out, "metrics.csv"), newline="") as f:
        assert [r["iteration"] for r in csv.DictReader(f)] == ["1"]
    assert navenv.agent.read_policy(os.path.join(out, "policy.json")).iteration == 1
    assert sorted(os.listdir(os.path.join(out, "checkpoints"))) == ["iter_000001.json"]


def test_navenv_eval_takes_the_torch_policys_actions(tmp_path):
    """An exported (untrained) policy: navenv-eval's actions on its own trajectory are the torch
    actor's on the same observations."""
    status, out = run_main(tmp_path, "--in-process")
    assert status == 0
    traj = str(tmp_path / "traj")
    p = subprocess.run([os.path.join(BIN_DIR, "navenv-eval"), "--policy", os.path.join(out, "policy.json"),
                        "--dataset", os.path.join(ROOT, "datasets", "safety.json"), "--split", "val", "--json",
                        "--trajectories", traj], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["tasks"] == 35
    pol = navenv.agent.read_policy(os.path.join(out, "policy.json"))
    actor = torch.nn.Sequential(*[m for k, (w, b) in enumerate(pol.layers()) for m in (
        torch.nn.Linear(w.shape[1], w.shape[0]), torch.nn.Tanh())][:-1])
    with torch.no_grad():
        for m, (w, b) in zip([m for m in actor if isinstance(m, torch.nn.Linear)], pol.layers()):
            m.weight.copy_(torch.from_numpy(w))
            m.bias.copy_(torch.from_numpy(b))
    lines = [json.loads(x) for f in sorted(glob.glob(os.path.join(traj, "*.jsonl")))[:3] for x in open(f)]
    # Line k holds the action of step k, taken on the observation of line k - 1 (within a task).
    pairs = [(prev["obs"], [ln["a"], ln["omega"]]) for prev, ln in zip(lines, lines[1:]) if ln["step"] > 0]
    obs = np.array([o for o, _ in pairs], np.float32)
    cpp = np.array([a for _, a in pairs], np.float32)
    norm = ppo_torch.ObsNormalizer(pol.obs_dim, True, pol.config["obs_clip"])
    norm.rms.mean, norm.rms.var = pol.obs_mean, pol.obs_var
    with torch.no_grad():
        u = actor(torch.from_numpy(norm.normalize(obs))).numpy()
    mine = pol.act_low + 0.5 * (np.clip(u, -1, 1) + 1) * (pol.act_high - pol.act_low)
    # float32 both sides, different tanh and summation order: 1e-5 of the larger action range (10).
    np.testing.assert_allclose(mine, cpp, atol=1e-4)
    assert len(pairs) > 10


def test_a_run_on_a_spawned_server(tmp_path):
    status, out = run_main(tmp_path, config=dict(TINY, total_steps=64, env={}))
    assert status == 0
    assert json.load(open(os.path.join(out, "config.json")))["backend"] == "spawn-server"
    assert navenv.agent.read_policy(os.path.join(out, "policy.json")).iteration == 1


def test_a_config_with_an_unknown_key_is_refused(tmp_path, capsys):
    status, _ = run_main(tmp_path, "--in-process", config=dict(TINY, learning_rat=1.0))
    assert status == 1
    assert "tiny.json: learning_rat: unknown key" in capsys.readouterr().err


def test_help_runs():
    p = subprocess.run([sys.executable, os.path.join(ROOT, "learners", "ppo_torch.py"), "--help"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and "--in-process" in p.stdout


def test_the_policy_loss_and_its_gradients_are_the_cpp_ones():
    rng = np.random.default_rng(7)
    B, A = 256, 2
    mean = rng.normal(size=(B, A)).astype(np.float32)
    log_std = np.array([-0.3, 0.2], np.float32)
    actions = (mean + np.exp(log_std) * rng.normal(size=(B, A))).astype(np.float32)
    old = (ppo_torch.gaussian_log_prob(torch, torch.from_numpy(mean), torch.from_numpy(log_std),
                                       torch.from_numpy(actions)).numpy() + rng.normal(0, 0.2, B)).astype(np.float32)
    adv = rng.normal(size=B).astype(np.float32)
    loss, pg, ent, kl, cf, dmean, dls = _agent.ppo_policy_loss(mean, log_std, actions, old, adv, 0.2, 0.01)
    m, ls = torch.tensor(mean, requires_grad=True), torch.tensor(log_std, requires_grad=True)
    tloss, st = ppo_torch.ppo_policy_loss(torch, m, ls, torch.from_numpy(actions), torch.from_numpy(old),
                                          torch.from_numpy(adv), 0.2, 0.01)
    tloss.backward()
    assert tloss.item() == pytest.approx(loss, rel=1e-5)
    assert (st["pg_loss"], st["entropy"], st["clipfrac"]) == (pytest.approx(pg, rel=1e-5), pytest.approx(ent), cf)
    assert st["approx_kl"] == pytest.approx(kl, rel=1e-4)
    np.testing.assert_allclose(m.grad.numpy(), dmean, rtol=1e-4, atol=1e-7)
    np.testing.assert_allclose(ls.grad.numpy(), dls, rtol=1e-4, atol=1e-7)


def test_two_runs_of_one_seed_write_the_same_metrics(tmp_path):
    """Apart from the timing columns, with 1 and with 2 torch threads."""
    timing = {c.name for c in navenv.agent.METRICS_COLUMNS if c.timing}
    tables = []
    for threads in ("1", "2"):
        d = tmp_path / threads
        d.mkdir()
        status, out = run_main(d, "--in-process", "--threads", threads)
        assert status == 0
        with open(os.path.join(out, "metrics.csv"), newline="") as f:
            tables.append([{k: v for k, v in r.items() if k not in timing} for r in csv.DictReader(f)])
    assert len(tables[0]) == 2 and tables[0] == tables[1]


# ---- the whole update against the C++ learner ------------------------------------------------

def copy_cpp_weights(cpp, learner):
    """The C++ learner's networks and log-std into the PyTorch learner's."""
    ag = learner.agent
    for name, seq in (("actor", ag.actor_mean), ("critic", ag.critic), ("cost_critic", ag.cost_critic)):
        lins = [m for m in seq if isinstance(m, torch.nn.Linear)]
        layers = cpp.layers(name)
        assert len(lins) == len(layers)
        for lin, (w, b) in zip(lins, layers):
            assert tuple(lin.weight.shape) == w.shape
            lin.weight.data.copy_(torch.from_numpy(w))
            lin.bias.data.copy_(torch.from_numpy(b))
    ag.actor_logstd.data.copy_(torch.from_numpy(cpp.log_std))


def assert_same_weights(cpp, learner, atol):
    ag = learner.agent
    for name, seq in (("actor", ag.actor_mean), ("critic", ag.critic), ("cost_critic", ag.cost_critic)):
        lins = [m for m in seq if isinstance(m, torch.nn.Linear)]
        for k, (lin, (w, b)) in enumerate(zip(lins, cpp.layers(name))):
            np.testing.assert_allclose(lin.weight.detach().numpy(), w, rtol=0, atol=atol, err_msg=f"{name} W{k}")
            np.testing.assert_allclose(lin.bias.detach().numpy(), b, rtol=0, atol=atol, err_msg=f"{name} b{k}")
    np.testing.assert_allclose(ag.actor_logstd.detach().numpy(), cpp.log_std, rtol=0, atol=atol, err_msg="log_std")


@pytest.mark.parametrize("variant", ["ppo", "lppo-pid", "lppo-gradient"])
def test_the_updates_are_the_cpp_learners_term_by_term(variant):
    # The two learners from the same weights, on the same rollouts (the PyTorch one replays the
    # C++ samples): every stored term, every loss and every weight after three iterations agree
    # to float32 rounding. One minibatch per epoch, so the minibatch order (each learner's own
    # random numbers) does not enter; four epochs, so Adam's moments and the clip carry over.
    over = dict(num_envs=8, rollout_steps=32, num_minibatches=1, update_epochs=4, learning_rate=3e-3,
                total_steps=256 * 4, actor_hidden=[16, 16], critic_hidden=[16, 16], gamma=0.99, ent_coef=0.01,
                max_grad_norm=0.5, seed=5)
    if variant != "ppo":
        over.update(lagrangian=variant.split("-")[1], cost_limit=0.5, lambda_init=0.1)
    cfg = cpp_config(**over)
    cpp = navenv.agent.Learner(cfg, 3, [-2.0], [2.0])
    learner = ppo_torch.Learner(torch, cfg, 3, [-2.0], [2.0])
    copy_cpp_weights(cpp, learner)
    env = SyntheticEnv(cfg["num_envs"], seed=3)
    T = cfg["rollout_steps"]
    for it in range(3):
        env.costs = []
        for t in range(T):
            actions = cpp.act(env.obs)
            sample = cpp.rollout()["actions_unclipped"][t]
            np.testing.assert_allclose(learner.act_step(env.obs, sample=sample), actions, rtol=0, atol=1e-6)
            reward, cost, term, trunc, final = env.step(actions)
            cpp.record(reward, cost, term, trunc, final)
            learner.record(reward, cost, term, trunc, final)
        cpp.bootstrap(env.obs)
        learner.bootstrap(env.obs)
        ro = cpp.rollout()
        np.testing.assert_allclose(learner.obs, ro["obs_normalized"], rtol=0, atol=1e-5, err_msg=f"obs, it {it}")
        np.testing.assert_allclose(learner.logp, ro["logprob"], rtol=0, atol=1e-4, err_msg=f"logprob, it {it}")
        np.testing.assert_allclose(learner.val, ro["values"], rtol=0, atol=1e-5, err_msg=f"values, it {it}")
        np.testing.assert_allclose(learner.rew, ro["rewards"], rtol=1e-5, atol=1e-6, err_msg=f"rewards, it {it}")
        if variant != "ppo":
            np.testing.assert_allclose(learner.cval, ro["cost_values"], rtol=0, atol=1e-5, err_msg=f"cvalues, it {it}")
        jc = float(np.mean(env.costs)) if env.costs else None
        want, got = cpp.update(jc), learner.update(jc)
        for k in ("lambda", "learning_rate", "pg_loss", "v_loss", "c_loss", "entropy", "approx_kl", "clipfrac",
                  "explained_variance", "epochs", "minibatches"):
            assert got[k] == pytest.approx(want[k], rel=1e-4, abs=1e-6), (k, it, got[k], want[k])
        assert_same_weights(cpp, learner, atol=1e-5)
    np.testing.assert_allclose(learner.obs_norm.rms.mean, cpp.obs_mean, rtol=1e-9)
    np.testing.assert_allclose(learner.obs_norm.rms.var, cpp.obs_var, rtol=1e-9)
    assert learner.rew_scaler.rms.var[0] == pytest.approx(cpp.reward_var, rel=1e-9)
