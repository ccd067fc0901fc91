#!/usr/bin/python3
"""PPO / Lagrangian PPO in PyTorch on navenv: the learner that swaps in for navenv-train.

One file in the layout of CleanRL's ppo_continuous_action.py, with the algorithm choices of the
C++ learner in agent/ (docs/agent.md), so that the two can be compared on the same configs:

- the agent/configs/*.json keys, read by the C++ loader (navenv.agent.load_config: defaults
  filled, unknown keys refused);
- tanh MLPs for the policy mean and the reward and cost critics, orthogonal init (gain sqrt 2,
  policy output 0.01, critic outputs 1), zero biases, a state-independent log-std;
- actions u ~ N(mean, exp(log_std)) stored unclipped, clipped to [-1, 1] and mapped affinely to
  the env's physical bounds (with noise_correlation > 0 the noise is AR(1) per env, restarted at
  each episode and rollout; log_std held in [log_std_min, log_std_max]);
- a running observation normaliser (updated with each step's observations before they are
  normalised) and reward scaling by the running std of each env's discounted return;
- GAE over the rollout, truncated episodes bootstrapped from V(final_obs), terminated ones not;
- per-minibatch advantage standardisation; LPPO's penalised advantage (A_r - lambda A_c) /
  (1 + lambda) with the multiplier updated once per iteration from the mean episode cost by
  gradient ascent (Adam) or the PID rule;
- one Adam (eps 1e-5) and one gradient-norm clip per network, a linearly annealed learning
  rate, clipped surrogate + entropy bonus, the KL early stop after a minibatch.

It trains through the navenv package: a navenv-server spawned by default, --server NAME to attach
to one, --in-process for make_vec. It writes a run folder like navenv-train's (config.json,
metrics.csv with the same columns, policy.json and checkpoints/iter_N.json in the policy format
navenv-eval reads).

    PYTHONPATH=build/release/python /usr/bin/python3 learners/ppo_torch.py \\
        --config agent/configs/ppo.json --dataset datasets/safety700.json --out runs/ppo-torch
"""
import argparse
import json
import math
import os
import signal
import sys
import time

import numpy as np

HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


def import_navenv(build):
    """navenv from PYTHONPATH, else from <build>/python (the build's package)."""
    try:
        import navenv.agent
        import navenv.train  # noqa: F401
    except ImportError:
        sys.path.insert(0, os.path.join(build, "python"))
        try:
            import navenv.agent  # noqa: F401 (the package and its agent and train modules)
            import navenv.train  # noqa: F401
        except ImportError as e:
            sys.exit(f"ppo_torch.py: cannot import navenv ({e}); build it "
                     f"(cmake --build --preset release) or set PYTHONPATH=<build>/python")
    return sys.modules["navenv"]


def parse_args(argv=None):
    p = argparse.ArgumentParser(
        prog="ppo_torch.py", description="PPO / Lagrangian PPO in PyTorch on navenv (the learner that "
        "swaps in for navenv-train); same configs, metrics.csv columns and policy files")
    p.add_argument("--config", required=True, help="agent config JSON (agent/configs/ppo.json or lppo.json)")
    p.add_argument("--dataset", help="dataset JSON (datasets/safety700.json); required unless --server")
    p.add_argument("--out", required=True, help="run directory (runs/X)")
    p.add_argument("--steps", type=int, help="override the config's total_steps")
    p.add_argument("--seed", type=int, help="override the config's seed")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--in-process", action="store_true", help="step the envs in this process (navenv.make_vec)")
    mode.add_argument("--server", metavar="NAME", help="attach to a running navenv-server by name")
    p.add_argument("--threads", type=int, default=2, help="torch.set_num_threads (default 2)")
    p.add_argument("--cpu", type=int, help="pin this process (every torch thread) to this CPU and a spawned "
                   "server to the next one")
    p.add_argument("--build", default="build/release",
                   help="build directory whose python/ holds navenv when it is not on PYTHONPATH")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier run in --out")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    a = p.parse_args(argv)
    # As navenv-train's validators (navenv/util/cli.hpp): no empty path, no number out of range.
    for opt in ("config", "dataset", "out", "build"):
        if getattr(a, opt) == "":
            p.error(f"--{opt}: empty path")
    if a.steps is not None and not 0 < a.steps < 2**63:
        p.error("--steps must be in [1, 2^63 - 1]")
    if a.seed is not None and not 0 <= a.seed < 2**64:
        p.error("--seed must be in [0, 2^64 - 1]")
    if a.threads < 1:
        p.error("--threads must be >= 1")
    allowed = sorted(os.sched_getaffinity(0))
    if a.cpu is not None and a.cpu not in allowed:
        p.error(f"--cpu: expected one of the CPUs this process may run on ({', '.join(map(str, allowed))}), "
                f"got {a.cpu}")
    if not a.server and not a.dataset:
        p.error("--dataset is required unless --server")
    return a


# ---- the pure parts (tested against hand-computed values and the C++ in tests/python) -------

class RunningMeanStd:
    """Per-dimension running mean and variance in float64, Chan's merge of each batch; starts at
    mean 0, var 1, count 1e-4 (agent/src/normalizer.cpp)."""

    def __init__(self, dim):
        self.count = 1e-4
        self.mean = np.zeros(dim)
        self.var = np.ones(dim)

    def update(self, x):
        x = np.asarray(x, dtype=np.float64)
        n = x.shape[0]
        if n == 0:
            return
        bmean = x.mean(axis=0)
        bm2 = ((x - bmean) ** 2).sum(axis=0)
        tot = self.count + n
        delta = bmean - self.mean
        m2 = self.var * self.count + bm2 + delta * delta * self.count * n / tot
        self.mean = self.mean + delta * n / tot
        self.var = m2 / tot
        self.count += n


class ObsNormalizer:
    """clip((x - mean) / sqrt(var + 1e-8), +-clip) as float32; identity when disabled."""

    def __init__(self, dim, enabled=True, clip=10.0):
        self.enabled, self.clip, self.rms = enabled, clip, RunningMeanStd(dim)

    def update(self, obs):
        if self.enabled:
            self.rms.update(obs)

    def normalize(self, obs):
        obs = np.asarray(obs, dtype=np.float32)
        if not self.enabled:
            return obs.copy()
        z = (obs - self.rms.mean) / np.sqrt(self.rms.var + 1e-8)
        return np.clip(z, -self.clip, self.clip).astype(np.float32)


class RewardScaler:
    """r / sqrt(var(G) + 1e-8), clipped, where G is each env's running discounted return (reset
    where an episode ended)."""

    def __init__(self, num_envs, enabled=True, gamma=0.99, clip=10.0):
        self.enabled, self.gamma, self.clip = enabled, gamma, clip
        self.returns = np.zeros(num_envs)
        self.rms = RunningMeanStd(1)

    def scale(self, reward, done):
        reward = np.asarray(reward, dtype=np.float32)
        if not self.enabled:
            return reward.copy()
        self.returns = self.returns * self.gamma + reward
        self.rms.update(self.returns[:, None])
        out = np.clip(reward / math.sqrt(self.rms.var[0] + 1e-8), -self.clip, self.clip).astype(np.float32)
        self.returns[np.asarray(done, dtype=bool)] = 0.0
        return out


def compute_gae(rewards, values, final_values, terminated, truncated, gamma, lam):
    """GAE over time-major (T, N) arrays, values (T + 1, N) with the bootstrap row last.
    Terminated steps have next value 0, truncated ones V(final_obs); neither carries the next
    step's advantage. In float64 from float32 inputs like agent/src/gae.cpp; float32 out."""
    T = rewards.shape[0]
    r = rewards.astype(np.float64)
    v = values.astype(np.float64)
    fv = final_values.astype(np.float64)
    term = np.asarray(terminated, dtype=bool)
    trunc = np.asarray(truncated, dtype=bool)
    adv = np.zeros(rewards.shape, dtype=np.float32)
    ret = np.zeros(rewards.shape, dtype=np.float32)
    next_adv = np.zeros(rewards.shape[1])
    for t in range(T - 1, -1, -1):
        next_value = np.where(term[t], 0.0, np.where(trunc[t], fv[t], v[t + 1]))
        delta = r[t] + gamma * next_value - v[t]
        carry = np.where(term[t] | trunc[t], 0.0, gamma * lam * next_adv)
        a = delta + carry
        adv[t] = a
        ret[t] = a + v[t]
        next_adv = a
    return adv, ret


class Lagrange:
    """LPPO's multiplier, one update per iteration from the mean episode cost (agent/src/lagrange.cpp):
    "gradient" (Adam ascent on lambda (J_c - d), OmniSafe's PPO-Lag), "pid" (Stooke et al. 2020
    with OmniSafe's EMA smoothing), "none" (lambda 0)."""

    def __init__(self, c):
        self.rule = c["lagrangian"]
        self.limit, self.lambda_max, self.lr = c["cost_limit"], c["lambda_max"], c["lambda_lr"]
        self.kp, self.ki, self.kd = c["pid_kp"], c["pid_ki"], c["pid_kd"]
        self.alpha_p, self.alpha_d = c["pid_delta_p_ema_alpha"], c["pid_delta_d_ema_alpha"]
        self.d_delay = c["pid_d_delay"]
        self.adam_m = self.adam_v = 0.0
        self.adam_t = 0
        self.pid_i = self.delta_p = self.cost_d = 0.0
        self.cost_ds = [0.0]
        self.value = 0.0 if self.rule == "none" else c["lambda_init"]

    def update(self, jc):
        if self.rule == "none":
            self.value = 0.0
        elif self.rule == "gradient":
            g = -(jc - self.limit)
            b1, b2, eps = 0.9, 0.999, 1e-8
            self.adam_t += 1
            self.adam_m = b1 * self.adam_m + (1 - b1) * g
            self.adam_v = b2 * self.adam_v + (1 - b2) * g * g
            mhat = self.adam_m / (1 - math.pow(b1, self.adam_t))
            vhat = self.adam_v / (1 - math.pow(b2, self.adam_t))
            self.value -= self.lr * mhat / (math.sqrt(vhat) + eps)
            self.value = min(max(self.value, 0.0), self.lambda_max)
        else:  # pid
            delta = jc - self.limit
            self.pid_i = max(0.0, self.pid_i + delta * self.ki)
            self.delta_p = self.alpha_p * self.delta_p + (1 - self.alpha_p) * delta
            self.cost_d = self.alpha_d * self.cost_d + (1 - self.alpha_d) * jc
            pid_d = max(0.0, self.cost_d - self.cost_ds[0])
            self.value = min(max(self.kp * self.delta_p + self.pid_i + self.kd * pid_d, 0.0), self.lambda_max)
            self.cost_ds.append(self.cost_d)
            if len(self.cost_ds) > self.d_delay:
                self.cost_ds.pop(0)
        return self.value


def gaussian_log_prob(torch, mean, log_std, actions):
    z = (actions - mean) / log_std.exp()
    return (-0.5 * z * z - log_std - HALF_LOG_2PI).sum(-1)


def ppo_policy_loss(torch, mean, log_std, actions, old_logp, adv, clip_coef, ent_coef):
    """(loss, stats): -mean(min(r A, clip(r) A)) - ent_coef H, r = exp(logp - old_logp)."""
    logratio = gaussian_log_prob(torch, mean, log_std, actions) - old_logp
    ratio = logratio.exp()
    pg_loss = -torch.min(ratio * adv, ratio.clamp(1 - clip_coef, 1 + clip_coef) * adv).mean()
    entropy = (log_std + 0.5 + HALF_LOG_2PI).sum()
    loss = pg_loss - ent_coef * entropy
    with torch.no_grad():
        stats = {"pg_loss": pg_loss.item(), "entropy": entropy.item(),
                 "approx_kl": ((ratio - 1) - logratio).mean().item(),
                 "clipfrac": ((ratio - 1).abs() > clip_coef).float().mean().item()}
    return loss, stats


def value_loss(torch, v, old_v, ret, clip, clip_coef):
    """0.5 mean((v - ret)^2); with clipping the larger of that and the clipped value's error."""
    err = (v - ret) ** 2
    if clip:
        v_clipped = old_v + (v - old_v).clamp(-clip_coef, clip_coef)
        err = torch.max(err, (v_clipped - ret) ** 2)
    return 0.5 * err.mean()


def standardize(x, scale=True):
    """x - mean, divided by (unbiased std + 1e-8) when scale."""
    x = x - x.mean()
    return x / (x.std() + 1e-8) if scale else x


def explained_variance(v, ret):
    """1 - Var(ret - v) / Var(ret), population variances; 0 when Var(ret) is 0."""
    v, ret = np.asarray(v, dtype=np.float64), np.asarray(ret, dtype=np.float64)
    var = ret.var()
    return 0.0 if var == 0 else float(1.0 - (ret - v).var() / var)


# ---- the networks ---------------------------------------------------------------------------

def make_agent(torch, obs_dim, act_dim, c):
    nn = torch.nn

    def mlp(sizes, out_gain):
        layers = []
        for k in range(len(sizes) - 1):
            lin = nn.Linear(sizes[k], sizes[k + 1])
            last = k == len(sizes) - 2
            nn.init.orthogonal_(lin.weight, out_gain if last else math.sqrt(2.0))
            nn.init.constant_(lin.bias, 0.0)
            layers.append(lin)
            if not last:
                layers.append(nn.Tanh())
        return nn.Sequential(*layers)

    class Agent(nn.Module):
        def __init__(self):
            super().__init__()
            self.actor_mean = mlp([obs_dim] + c["actor_hidden"] + [act_dim], 0.01)
            self.actor_logstd = nn.Parameter(torch.full((act_dim,), float(c["init_log_std"])))
            self.critic = mlp([obs_dim] + c["critic_hidden"] + [1], 1.0)
            self.cost_critic = mlp([obs_dim] + c["critic_hidden"] + [1], 1.0)

    return Agent()


# ---- the run's files ------------------------------------------------------------------------
# The run folder, the episode sums, the metrics rows and the checkpoint schedule are navenv-train's
# (navenv.train); config.json is this learner's own.

def write_json(obj, path):
    tmp = path + ".tmp"
    with open(tmp, "w") as f:
        json.dump(obj, f, indent=1)
        f.write("\n")
    os.replace(tmp, path)


def hms(s):
    t = int(s)
    return f"{t // 3600}:{t // 60 % 60:02d}:{t % 60:02d}"


# ---- the learner ----------------------------------------------------------------------------

class Learner:
    """The learner without the envs (as agent/include/navenv/agent/learner.hpp): per step
    act(obs) -> actions and record(...), then bootstrap(obs) and update(mean_episode_cost)."""

    def __init__(self, torch, cfg, obs_dim, act_low, act_high):
        self.torch, self.cfg = torch, cfg
        self.N, self.T = cfg["num_envs"], cfg["rollout_steps"]
        self.B, self.M = self.N * self.T, self.N * self.T // cfg["num_minibatches"]
        self.D, self.A = obs_dim, len(act_low)
        self.uses_cost = cfg["lagrangian"] != "none"
        self.act_low = np.asarray(act_low, dtype=np.float32)
        self.act_high = np.asarray(act_high, dtype=np.float32)
        self.agent = make_agent(torch, obs_dim, self.A, cfg)
        self.actor_params = list(self.agent.actor_mean.parameters()) + [self.agent.actor_logstd]
        lr = cfg["learning_rate"]
        self.opt_actor = torch.optim.Adam(self.actor_params, lr=lr, eps=1e-5)
        self.opt_critic = torch.optim.Adam(self.agent.critic.parameters(), lr=lr, eps=1e-5)
        self.opt_cost = torch.optim.Adam(self.agent.cost_critic.parameters(), lr=lr, eps=1e-5)
        self.obs_norm = ObsNormalizer(obs_dim, cfg["norm_obs"], cfg["obs_clip"])
        self.rew_scaler = RewardScaler(self.N, cfg["norm_reward"], cfg["gamma"], cfg["reward_clip"])
        self.lagrange = Lagrange(cfg)
        self.global_step = self.iteration = 0
        T, N, D, A = self.T, self.N, self.D, self.A
        # Rollout storage, time-major; the values have the bootstrap row last.
        self.obs = np.zeros((T, N, D), dtype=np.float32)
        self.act = np.zeros((T, N, A), dtype=np.float32)
        self.logp = np.zeros((T, N), dtype=np.float32)
        self.val = np.zeros((T + 1, N), dtype=np.float32)
        self.cval = np.zeros((T + 1, N), dtype=np.float32)
        self.fval = np.zeros((T, N), dtype=np.float32)
        self.fcval = np.zeros((T, N), dtype=np.float32)
        self.rew = np.zeros((T, N), dtype=np.float32)
        self.cost = np.zeros((T, N), dtype=np.float32)
        self.term = np.zeros((T, N), dtype=bool)
        self.trunc = np.zeros((T, N), dtype=bool)
        self.t = 0
        # noise_correlation: each env's AR(1) noise, restarted at a rollout's and an episode's start
        self.noise = np.zeros((N, A), dtype=np.float32)
        self.noise_fresh = np.ones(N, dtype=bool)

    def _values(self, net, obs_n):
        return net(self.torch.from_numpy(obs_n)).squeeze(-1).numpy()

    def act_step(self, obs, sample=None):
        """Samples actions for the raw observations (N, obs_dim): updates the normaliser, stores
        the normalised observation, unclipped sample, log-prob and values; physical actions out.
        `sample` (N, act_dim) replaces the draw (to replay another learner's rollout)."""
        torch, t, ag = self.torch, self.t, self.agent
        self.obs_norm.update(obs)
        on = self.obs_norm.normalize(obs)
        self.obs[t] = on
        with torch.no_grad():
            on_t = torch.from_numpy(on)
            mean = ag.actor_mean(on_t)
            xi = torch.randn(mean.shape)
            rho = self.cfg["noise_correlation"]
            if rho > 0:  # the marginal stays N(0, 1): the log-prob below is still the action's
                xi = xi.numpy()
                self.noise = np.where(self.noise_fresh[:, None], xi,
                                      np.float32(rho) * self.noise + np.float32(np.sqrt(1 - rho * rho)) * xi)
                self.noise_fresh[:] = False
                xi = torch.from_numpy(self.noise)
            u = mean + ag.actor_logstd.exp() * xi if sample is None else torch.from_numpy(
                np.asarray(sample, dtype=np.float32))
            self.logp[t] = gaussian_log_prob(torch, mean, ag.actor_logstd, u).numpy()
            self.act[t] = u.numpy()
            self.val[t] = ag.critic(on_t).squeeze(-1).numpy()
            if self.uses_cost:
                self.cval[t] = ag.cost_critic(on_t).squeeze(-1).numpy()
        self.global_step += self.N
        return self.to_env(self.act[t])

    def to_env(self, u):
        return self.act_low + 0.5 * (np.clip(u, -1.0, 1.0) + 1.0) * (self.act_high - self.act_low)

    def record(self, reward, cost, terminated, truncated, final_obs):
        """The step's outcome; final_obs[i] is read where env i was truncated and not terminated."""
        t = self.t
        term, trunc = np.asarray(terminated, dtype=bool), np.asarray(truncated, dtype=bool)
        self.cost[t], self.term[t], self.trunc[t] = cost, term, trunc
        self.noise_fresh |= term | trunc
        self.rew[t] = self.rew_scaler.scale(reward, term | trunc)
        self.fval[t] = 0.0
        self.fcval[t] = 0.0
        boot = np.flatnonzero(trunc & ~term)
        if boot.size:
            fo = self.obs_norm.normalize(np.stack([np.asarray(final_obs[i], dtype=np.float32) for i in boot]))
            with self.torch.no_grad():
                self.fval[t, boot] = self._values(self.agent.critic, fo)
                if self.uses_cost:
                    self.fcval[t, boot] = self._values(self.agent.cost_critic, fo)
        self.t += 1

    def bootstrap(self, obs):
        """After rollout_steps steps: the values of the observation the rollout stopped at."""
        assert self.t == self.T
        on = self.obs_norm.normalize(obs)
        with self.torch.no_grad():
            self.val[self.T] = self._values(self.agent.critic, on)
            if self.uses_cost:
                self.cval[self.T] = self._values(self.agent.cost_critic, on)

    def restart_rollout(self):
        """Drops a partial rollout (its steps are not trained on)."""
        self.global_step -= self.t * self.N
        self.t = 0
        self.noise_fresh[:] = True

    def _clip(self, params):
        if self.cfg["max_grad_norm"] > 0:
            self.torch.nn.utils.clip_grad_norm_(params, self.cfg["max_grad_norm"])

    def update(self, mean_episode_cost):
        """The multiplier (unchanged when no episode ended), GAE, the PPO epochs; stats out.
        Raises FloatingPointError when a loss or a parameter came out non-finite."""
        torch, cfg, ag = self.torch, self.cfg, self.agent
        T, B, M, D, A = self.T, self.B, self.M, self.D, self.A
        t0 = time.perf_counter()
        if self.uses_cost and mean_episode_cost is not None:
            self.lagrange.update(mean_episode_cost)
        lam = self.lagrange.value
        adv, ret = compute_gae(self.rew, self.val, self.fval, self.term, self.trunc, cfg["gamma"], cfg["gae_lambda"])
        lr = cfg["learning_rate"]
        if cfg["anneal_lr"]:  # linear decay to 0 at total_steps, taken where this rollout started
            lr *= max(0.0, 1.0 - (self.global_step - B) / cfg["total_steps"])
        for opt in (self.opt_actor, self.opt_critic, self.opt_cost):
            for g in opt.param_groups:
                g["lr"] = lr
        b_obs = torch.from_numpy(self.obs.reshape(B, D))
        b_act = torch.from_numpy(self.act.reshape(B, A))
        b_logp = torch.from_numpy(self.logp.reshape(B))
        b_adv, b_ret = torch.from_numpy(adv.reshape(B)), torch.from_numpy(ret.reshape(B))
        b_val = torch.from_numpy(self.val[:T].reshape(B))
        if self.uses_cost:
            cadv, cret = compute_gae(self.cost, self.cval, self.fcval, self.term, self.trunc, cfg["cost_gamma"],
                                     cfg["gae_lambda"])
            b_cadv, b_cret = torch.from_numpy(cadv.reshape(B)), torch.from_numpy(cret.reshape(B))
            b_cval = torch.from_numpy(self.cval[:T].reshape(B))
        sums = dict.fromkeys(("pg_loss", "v_loss", "c_loss", "entropy", "approx_kl", "clipfrac"), 0.0)
        epochs = minibatches = 0
        kl_stop = False
        while epochs < cfg["update_epochs"] and not kl_stop:
            epochs += 1
            perm = torch.randperm(B)
            for start in range(0, B, M):
                idx = perm[start:start + M]
                mb_obs = b_obs[idx]
                mb_adv = standardize(b_adv[idx]) if cfg["norm_adv"] else b_adv[idx]
                if self.uses_cost:
                    mb_cadv = standardize(b_cadv[idx], cfg["norm_cost_adv"])
                    mb_adv = (mb_adv - lam * mb_cadv) / (1.0 + lam)
                loss, st = ppo_policy_loss(torch, ag.actor_mean(mb_obs), ag.actor_logstd, b_act[idx], b_logp[idx],
                                           mb_adv, cfg["clip_coef"], cfg["ent_coef"])
                self.opt_actor.zero_grad()
                loss.backward()
                self._clip(self.actor_params)
                self.opt_actor.step()
                with torch.no_grad():  # actions are clipped: the entropy bonus alone would grow the std
                    ag.actor_logstd.clamp_(min=cfg["log_std_min"], max=cfg["log_std_max"])
                st["v_loss"] = self._fit(ag.critic, self.opt_critic, mb_obs, b_val[idx], b_ret[idx])
                st["c_loss"] = (self._fit(ag.cost_critic, self.opt_cost, mb_obs, b_cval[idx], b_cret[idx])
                                if self.uses_cost else 0.0)
                for k in sums:
                    sums[k] += st[k]
                minibatches += 1
                if cfg["target_kl"] > 0 and st["approx_kl"] > cfg["target_kl"]:
                    kl_stop = True
                    break
        out = {k: s / max(1, minibatches) for k, s in sums.items()}
        bad = [f"{k} = {out[k]}" for k in ("pg_loss", "v_loss", "c_loss", "entropy") if not math.isfinite(out[k])]
        bad += [f"parameter {n}" for n, p in ag.named_parameters() if not torch.isfinite(p).all()]
        if not math.isfinite(lam):
            bad.append(f"lambda = {lam}")
        if bad:
            raise FloatingPointError(f"iteration {self.iteration + 1}: training diverged, non-finite {bad[0]} "
                                     f"after the update (learning rate {lr:g})")
        out["explained_variance"] = explained_variance(self.val[:T].reshape(B), ret.reshape(B))
        out.update({"lambda": lam, "learning_rate": lr, "epochs": epochs, "minibatches": minibatches,
                    "kl_stop": kl_stop})
        out["seconds"] = time.perf_counter() - t0
        out["samples_per_second"] = minibatches * M / out["seconds"]
        self.iteration += 1
        self.t = 0
        self.noise_fresh[:] = True
        return out

    def _fit(self, net, opt, obs, old_v, ret):
        loss = value_loss(self.torch, net(obs).squeeze(-1), old_v, ret, self.cfg["clip_vloss"], self.cfg["clip_coef"])
        opt.zero_grad()
        loss.backward()
        self._clip(net.parameters())
        opt.step()
        return loss.item()

    def trained_steps(self):
        return self.global_step - self.t * self.N

    def save_policy(self, navenv, path, meta):
        """The policy file navenv-eval reads (the C++ writer, navenv.agent.write_policy)."""
        layers = [(m.weight.detach().numpy(), m.bias.detach().numpy())
                  for m in self.agent.actor_mean if isinstance(m, self.torch.nn.Linear)]
        rms = self.obs_norm.rms
        navenv.agent.write_policy(path, config=self.cfg, layers=layers,
                                  log_std=self.agent.actor_logstd.detach().numpy(), obs_mean=rms.mean,
                                  obs_var=rms.var, obs_count=rms.count, act_low=self.act_low,
                                  act_high=self.act_high, global_step=self.trained_steps(),
                                  iteration=self.iteration, meta=meta)

    def act_mean(self, obs):
        """The deterministic action (what navenv-eval takes) of raw observations (n, obs_dim)."""
        with self.torch.no_grad():
            mean = self.agent.actor_mean(self.torch.from_numpy(self.obs_norm.normalize(obs)))
        return self.to_env(mean.numpy())


# ---- training -------------------------------------------------------------------------------

class Stop(Exception):
    pass


def progress_line(r, iters_total):
    return (f"iter {r['iteration']:4d}/{iters_total}  steps {r['env_steps']:9d}  {r['steps_per_s']:6.0f} steps/s  "
            f"ret {r['mean_return']:7.1f}  cost {r['mean_episode_cost']:6.2f}  SR {r['success_rate']:5.1f}%  "
            f"CR {r['collision_rate']:5.1f}%  lambda {r['lambda']:.3f}  kl {r['approx_kl']:.4f}  "
            f"ent {r['entropy']:.2f}  roll {r['rollout_s']:.1f}s upd {r['update_s']:.1f}s  {hms(r['wall_time_s'])}")


def main(argv=None):
    a = parse_args(argv)
    if a.cpu is not None:  # before torch starts its threads: they inherit the mask
        os.sched_setaffinity(0, {a.cpu})
    navenv = import_navenv(a.build)
    import torch
    torch.set_num_threads(a.threads)
    try:
        cfg, env_cfg = navenv.agent.load_config(a.config, seed=a.seed, total_steps=a.steps)
        # One trainer per folder, held until main returns; an earlier run only with --overwrite.
        folder = navenv.train.RunFolder(a.out, "overwrite" if a.overwrite else "refuse", env_cfg)  # noqa: F841
    except (ValueError, OSError) as e:
        print(f"ppo_torch.py: error: {e}", file=sys.stderr)
        return 1
    seed = cfg["seed"]
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)
    stop = []
    for s in (signal.SIGINT, signal.SIGTERM):  # stop after the step in flight, save, exit 130
        signal.signal(s, lambda signum, frame: stop.append(signum))

    try:
        src = navenv.train.TrainingEnvs(a.dataset, cfg, env_cfg, server=a.server, in_process=a.in_process,
                                        server_cpu=None if a.cpu is None else (a.cpu + 1) % os.cpu_count(),
                                        source=a.config)
    except (ValueError, OSError, RuntimeError, TimeoutError) as e:
        print(f"ppo_torch.py: error: {e}", file=sys.stderr)
        return 1
    envs = src.envs
    space = envs.single_action_space
    learner = Learner(torch, cfg, envs.single_observation_space.shape[0], space.low, space.high)
    meta = {"env_config": env_cfg, "dataset": a.dataset or "", "backend": src.backend,
            "learner": "learners/ppo_torch.py"}
    command = " ".join([sys.executable, sys.argv[0]] + (sys.argv[1:] if argv is None else list(argv)))
    write_json({"agent": cfg, "env": env_cfg, "dataset": a.dataset or "", "backend": src.backend,
                "learner": "learners/ppo_torch.py", "torch": torch.__version__,
                "torch_threads": torch.get_num_threads(), "cpu": a.cpu, "command": command},
               os.path.join(a.out, "config.json"))
    B, T = learner.B, learner.T
    iters_total = -(-cfg["total_steps"] // B)
    if not a.quiet:
        print(f"ppo_torch.py: {'LPPO' if learner.uses_cost else 'PPO'}, {cfg['lagrangian']}, {src.backend} "
              f"({learner.N} envs) on {a.dataset or '(server dataset)'}; {iters_total} iterations of {B} steps "
              f"(seed {seed}, torch {torch.__version__}, {torch.get_num_threads()} threads) -> {a.out}", flush=True)

    metrics = navenv.agent.MetricsWriter(os.path.join(a.out, "metrics.csv"))
    t_start = time.perf_counter()
    status, message, save = 0, "done", True
    committed = 0  # the last iteration both policy.json and metrics.csv hold
    try:
        next_obs, _ = envs.reset(seed=seed)
        while learner.global_step < cfg["total_steps"]:
            t_iter = time.perf_counter()
            ep = navenv.train.EpisodeStats()
            next_obs = navenv.train.rollout(envs, learner, T, next_obs, ep, stop=lambda: bool(stop))
            if next_obs is None:
                raise Stop()
            rollout_s = time.perf_counter() - t_iter
            us = learner.update(ep.mean_cost() if ep.episodes else None)
            now = time.perf_counter()
            row = navenv.train.metrics_row(ep, us, iteration=learner.iteration, env_steps=learner.global_step,
                                           batch=B, rollout_s=rollout_s, iteration_s=now - t_iter,
                                           wall_s=now - t_start)
            # The row stays only if policy.json holds its iteration (navenv.agent.MetricsWriter).
            metrics.write(row)
            try:
                learner.save_policy(navenv, os.path.join(a.out, "policy.json"), meta)
            except BaseException:
                metrics.retract()
                raise
            committed = learner.iteration
            if not a.quiet:
                print(progress_line(row, iters_total), flush=True)
            if navenv.train.checkpoint_due(learner.iteration, cfg["checkpoint_every"]):
                learner.save_policy(navenv, navenv.train.checkpoint_path(a.out, learner.iteration), meta)
            if stop:
                raise Stop()
    except Stop:
        status, message = 130, "interrupted, stopped cleanly"
    except FloatingPointError as e:  # the diverged weights are not saved
        status, save = 1, False
        message = f"{e}; not saved, {a.out}/policy.json keeps iteration {learner.iteration}"
    except Exception as e:  # a dead server or a refused step: the last update's policy is kept
        status = 1
        if learner.iteration != committed:  # updated, but its row and policy not written
            save = False
            message = f"{type(e).__name__}: {e} ({a.out}/policy.json and metrics.csv keep iteration {committed})"
        else:
            message = f"{type(e).__name__}: {e} (policy of iteration {learner.iteration} saved to {a.out}/policy.json)"
    finally:
        metrics.close()
        src.close()
    if save:
        learner.restart_rollout()
        learner.save_policy(navenv, os.path.join(a.out, "policy.json"), meta)
    if status == 1:
        print(f"ppo_torch.py: error: {message}", file=sys.stderr)
    else:
        print(f"ppo_torch.py: {message} after {learner.global_step} steps ({hms(time.perf_counter() - t_start)}); "
              f"policy {a.out}/policy.json", flush=True)
    return status


if __name__ == "__main__":
    sys.exit(main())
