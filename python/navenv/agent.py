"""navenv.agent: the C++ learner's configs, metrics table and policy files, for learners in Python.

Everything here goes through the C++ code that navenv-train and navenv-eval run (navenv._agent),
so a Python learner reads the same agent/configs/*.json keys (defaults filled, unknown keys
refused), writes the same metrics.csv columns in the same formats, and exports a policy file
that navenv-eval and every evaluation script read unchanged. Errors are ValueError naming the
file and the field ("ppo.json: gamma: must be in (0, 1]").
"""
import json
import os

import numpy as np

from . import _agent
from .datasets import nonempty_path


def load_config(path, seed=None, total_steps=None):
    """An agent config file as navenv-train reads it: (agent, env), two dicts with every field.

    `seed` and `total_steps` override the file (navenv-train's --seed and --steps) and are
    validated with the rest ("command line: total_steps: must be > 0").
    """
    both = json.loads(_agent.load_config(os.fspath(path)))
    agent = both["agent"]
    if seed is not None:
        agent["seed"] = seed
    if total_steps is not None:
        agent["total_steps"] = total_steps
    if seed is not None or total_steps is not None:
        agent = resolve_config(agent, "command line")
    return agent, both["env"]


def resolve_config(agent, source="config"):
    """An agent config dict -> every field, validated by the C++ loader (errors name `source`)."""
    return json.loads(_agent.resolve_config(json.dumps(agent), source))


class MetricsColumn:
    __slots__ = ("name", "format", "kind", "timing")

    def __init__(self, name, fmt, kind, timing):
        self.name, self.format, self.kind, self.timing = name, fmt, kind, timing

    def __repr__(self):
        return f"MetricsColumn({self.name!r}, {self.format!r}, {self.kind!r}, timing={self.timing})"


#: metrics.csv's columns in order (kMetricsColumns): name, printf format, "real"/"integer", and
#: whether the value depends on the machine's speed rather than only on the seed.
METRICS_COLUMNS = tuple(MetricsColumn(*c) for c in _agent.metrics_columns())


def metrics_csv_header():
    """The header line of metrics.csv (no newline)."""
    return _agent.metrics_csv_header()


def metrics_csv_row(values):
    """One metrics.csv line (no newline) from a dict holding exactly the columns; nan for an
    episode statistic of an iteration where no episode ended, as navenv-train writes it."""
    return _agent.metrics_csv_row(dict(values))


class MetricsWriter:
    """metrics.csv: the header, then one row per iteration (navenv-train's MetricsFile). A row
    stays only while its iteration's checkpoint does: append it, write the checkpoint, and
    retract() the row if that failed. With `resume_iteration` K an existing file keeps its rows
    of iterations up to K and is appended to."""

    def __init__(self, path, resume_iteration=None):
        self._f = _agent.MetricsFile(nonempty_path(path, "metrics.csv"), resume_iteration)

    def write(self, values):
        self._f.append(metrics_csv_row(values))  # checked before anything is written

    def retract(self):
        """Takes back the last row written."""
        self._f.retract()

    def close(self):
        self._f = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class RunLock:
    """The run folder's lock (navenv-train's): created with the folder if missing, held until
    release() or the process ends; ValueError naming the holder if another process has it."""

    def __init__(self, folder, option="--out"):
        self._lock = _agent.RunLock(os.fspath(folder), option)
        self.path = self._lock.path

    def release(self):
        self._lock.release()


def write_policy(path, *, config, layers, log_std, obs_mean, obs_var, obs_count, act_low,
                 act_high, global_step=0, iteration=0, meta=None):
    """Writes a policy file (kind "policy", the layout navenv-train's policy.json has), atomically.

    config: the agent config dict the policy was trained with (its actor_hidden, norm_obs and
    obs_clip describe the network); layers: [(W, b), ...] with W of shape (out, in) as
    torch.nn.Linear keeps it, tanh between layers, linear output in [-1, 1] before the affine map
    to [act_low, act_high]; log_std: (act_dim,); obs_mean, obs_var, obs_count: the observation
    normaliser (float64); meta: stored as is (navenv-eval reads meta["env_config"]).
    """
    _agent.write_policy(
        os.fspath(path), json.dumps(config),
        [(np.asarray(w, dtype=np.float32), np.asarray(b, dtype=np.float32)) for w, b in layers],
        np.asarray(log_std, dtype=np.float32), np.asarray(obs_mean, dtype=np.float64),
        np.asarray(obs_var, dtype=np.float64), float(obs_count),
        np.asarray(act_low, dtype=np.float32), np.asarray(act_high, dtype=np.float32),
        int(global_step), int(iteration), json.dumps({} if meta is None else meta))


class PolicyFile:
    """A policy or checkpoint file read by the C++ loader navenv-eval uses.

    act_mean(obs) is the deterministic action navenv-eval takes: obs (n, obs_dim) float32 raw
    observations -> (n, act_dim) physical actions.
    """

    def __init__(self, path):
        self.path = os.fspath(path)
        self._p = _agent.PolicyFile(self.path)
        self.config = json.loads(self._p.config_json)
        self.meta = json.loads(self._p.meta_json)
        self.obs_dim, self.act_dim = self._p.obs_dim, self._p.act_dim
        self.act_low = np.array(self._p.act_low, dtype=np.float32)
        self.act_high = np.array(self._p.act_high, dtype=np.float32)
        self.log_std = np.array(self._p.log_std, dtype=np.float32)
        self.obs_mean = np.array(self._p.obs_mean)
        self.obs_var = np.array(self._p.obs_var)
        self.obs_count = self._p.obs_count
        self.global_step, self.iteration = self._p.global_step, self._p.iteration

    def layers(self):
        """[(W (out, in), b (out,)), ...] as float32 copies."""
        return [(w, b) for w, b in self._p.layers()]

    def act_mean(self, obs):
        return self._p.act_mean(np.asarray(obs, dtype=np.float32))


def read_policy(path):
    """PolicyFile(path)."""
    return PolicyFile(path)


class Learner:
    """navenv-train's C++ learner over envs the caller steps, one iteration at a time:

        for t in range(config["rollout_steps"]):
            actions = learner.act(obs)                 # (num_envs, act_dim) physical actions
            obs, reward, cost, terminated, truncated, final_obs = <step the envs>
            learner.record(reward, cost, terminated, truncated, final_obs)
        learner.bootstrap(obs)
        stats = learner.update(mean_episode_cost)      # None when no episode ended

    config: an agent config dict (resolve_config fills the defaults). rollout() gives the stored
    rollout and layers("actor" | "critic" | "cost_critic") the networks ([(W (out, in), b)]), as
    copies: what tests/python/test_ppo_torch.py holds the PyTorch learner against.
    """

    def __init__(self, config, obs_dim, act_low, act_high):
        self.config = resolve_config(config)
        self._l = _agent.Learner(json.dumps(self.config), int(obs_dim),
                                 [float(x) for x in act_low], [float(x) for x in act_high])

    def act(self, obs):
        return self._l.act(np.asarray(obs, dtype=np.float32))

    def record(self, reward, cost, terminated, truncated, final_obs):
        self._l.record(np.asarray(reward, dtype=np.float32), np.asarray(cost, dtype=np.float32),
                       np.asarray(terminated, dtype=np.uint8), np.asarray(truncated, dtype=np.uint8),
                       np.asarray(final_obs, dtype=np.float32))

    def bootstrap(self, obs):
        self._l.bootstrap(np.asarray(obs, dtype=np.float32))

    def update(self, mean_episode_cost=None):
        return self._l.update(mean_episode_cost)

    def rollout(self):
        """{obs_normalized (T, N, D), actions_unclipped (T, N, A), logprob (T, N), values and
        cost_values (T + 1, N; the bootstrap row last), rewards (T, N; scaled)}."""
        return self._l.rollout()

    def layers(self, net="actor"):
        return [(w, b) for w, b in self._l.layers(net)]

    @property
    def log_std(self):
        return np.array(self._l.log_std, dtype=np.float32)

    @property
    def obs_mean(self):
        return np.array(self._l.obs_mean)

    @property
    def obs_var(self):
        return np.array(self._l.obs_var)

    @property
    def reward_var(self):
        return self._l.reward_var

    @property
    def lagrange_multiplier(self):
        return self._l.lagrange_multiplier

    @property
    def global_step(self):
        return self._l.global_step

    @property
    def iteration(self):
        return self._l.iteration
