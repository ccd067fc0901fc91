"""navenv.train: the training harness navenv-train runs (navenv::train, train/), for learners in Python.

A learner in Python keeps its networks, losses and optimiser steps; the rest is here, in the C++
code navenv-train uses, so that a Python run's folder, statistics and metrics mean what a C++
run's do:

- TrainingEnvs: the envs a trainer steps, navenv-train's three backends (a spawned server, a
  running one, this process) with its checks;
- RunFolder: the run folder, locked while the run lives; an earlier run refused, replaced or
  resumed; checkpoints/ and env_config.json made (train/src/run_folder.cpp);
- EpisodeStats: the sums over the episodes that ended (return, cost, length, outcome, clearance,
  MMC), as navenv-train, navenv-eval and navenv-soak sum them (env/episode_stats.hpp);
- rollout: one rollout over a same-step VectorEnv into a learner;
- metrics_row: an iteration's metrics.csv row from its episodes, its update and its times
  (train/src/metrics_row.cpp); write it with navenv.agent.MetricsWriter;
- checkpoint_path, checkpoint_due: the schedule of checkpoints/iter_N.json.

Errors are ValueError naming what is wrong.
"""
import json
import os

import numpy as np

from . import _train
from .datasets import nonempty_path

_EARLIER = ("refuse", "resume", "overwrite")


class RunFolder:
    """A run folder (runs/X), locked until close() or the end of a `with` block.

    earlier: what to do with an earlier run in it: "refuse" (the default: a new run needs an
    empty folder), "resume" (its files stay) or "overwrite" (they are removed first).
    env_config: the env config dict, written to env_config.json. `option` names the folder in
    errors ("--out"); resumable: the learner can continue a run, so a refusal offers --resume."""

    def __init__(self, out, earlier="refuse", env_config=None, option="--out", resumable=False):
        if earlier not in _EARLIER:
            raise ValueError(f"earlier must be one of {', '.join(_EARLIER)} (got {earlier!r})")
        self._f = _train.RunFolder(nonempty_path(out, option), earlier, json.dumps(env_config or {}), option,
                                   resumable)
        self.path = self._f.path

    def file(self, name):
        """The path of `name` in the folder."""
        return os.path.join(self.path, name)

    def close(self):
        """Releases the folder's lock."""
        self._f.release()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class TrainingEnvs:
    """The vector env of a training run, as navenv-train opens it (same-step autoreset, the train
    split, random task order, the agent config's num_envs, groups and seed), and the server it may
    run on; close() closes them in that order.

    Backends: a navenv.spawn_server child on `dataset` (the default; `server_cpu` pins it), a
    running server named `server` (refused unless it serves the train split with same-step
    autoreset), or this process (`in_process`, navenv.make_vec). `backend` says which
    ("spawn-server", "server", "in-process", navenv-train's names); `envs` is the VectorEnv.
    `source` names the agent config in errors."""

    def __init__(self, dataset, agent_config, env_config, server=None, in_process=False, server_cpu=None,
                 source="agent config"):
        from .server import spawn_server
        from .vector import connect, make_vec
        self._server = self.envs = None
        kw = dict(split="train", order="random", seed=agent_config["seed"], config=env_config,
                  autoreset_mode="same-step")
        if in_process:
            self.backend = "in-process"
            self.envs = make_vec(dataset, agent_config["num_envs"], **kw)
        elif server:
            self.backend = "server"
            self.envs = connect(server, timeout=10.0)
            split = self.envs.navenv_spec.get("split", "train")
            autoreset = self.envs.navenv_spec.get("autoreset")
            if split != "train" or autoreset != "same-step":
                self.envs.close()
                raise ValueError(f"server '{server}' serves the {split} split with autoreset {autoreset}; training "
                                 "draws from train with same-step autoreset (start it with --split train "
                                 "--autoreset same-step, its defaults)")
        else:
            self.backend = "spawn-server"
            self._server = spawn_server(dataset, agent_config["num_envs"], groups=agent_config["groups"],
                                        cpu=server_cpu, **kw)
            try:
                self.envs = self._server.__enter__().connect()
            except BaseException:  # the server goes with the failed connection
                self._server.__exit__(None, None, None)
                raise
        if self.envs.num_envs != agent_config["num_envs"]:
            n = self.envs.num_envs
            self.close()
            raise ValueError(f"the envs number {n}, but {source} asks for num_envs {agent_config['num_envs']}")

    def close(self):
        if self.envs is not None:
            self.envs.close()
            self.envs = None
        if self._server is not None:
            server, self._server = self._server, None
            server.__exit__(None, None, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class EpisodeStats:
    """Sums over finished episodes; the means and rates are nan without an episode."""

    def __init__(self):
        self._s = _train.EpisodeStats()

    def add(self, outcome, length, ret, cost, min_clearance, mask=None):
        """Adds the rows whose outcome (0 none, 1 success, 2 collision, 3 timeout) is not none,
        and where `mask` is true if given."""
        self._s.add(np.asarray(outcome, np.uint8), np.asarray(length, np.int32), np.asarray(ret, np.float32),
                    np.asarray(cost, np.float32), np.asarray(min_clearance, np.float32),
                    None if mask is None else np.asarray(mask, bool))

    def add_final_info(self, infos):
        """Adds the episodes that ended at a step of a same-step VectorEnv (infos["final_info"]
        where infos["_final_info"])."""
        mask = infos.get("_final_info")
        if mask is None or not np.any(mask):
            return
        ep = infos["final_info"]
        self.add(ep["outcome"], ep["episode_length"], ep["episode_return"], ep["episode_cost"],
                 ep["episode_min_clearance"], mask)

    def __getattr__(self, name):  # episodes, success, ..., mean_return(), mmc(), success_rate(), ...
        return getattr(self._s, name)

    def __repr__(self):
        return (f"EpisodeStats(episodes={self.episodes}, success={self.success}, collision={self.collision}, "
                f"timeout={self.timeout})")


def rollout(envs, learner, steps, obs, episodes, stop=None):
    """`steps` steps of every env of a same-step VectorEnv into `learner`, then its bootstrap.

    Per step: actions = learner.act_step(obs); the env steps; learner.record(reward, cost,
    terminated, truncated, final_obs) with an ended env's last cost (its final_info's); the
    episodes that ended go to `episodes`. Then learner.bootstrap(next obs). Returns the next
    observations, or None if stop() became true after a step (the rollout is then incomplete).
    """
    for _ in range(steps):
        actions = learner.act_step(obs)
        obs, reward, terminated, truncated, infos = envs.step(actions)
        cost = infos["cost"]
        if "final_info" in infos:
            cost = np.where(infos["_final_info"], infos["final_info"]["cost"], cost)
        learner.record(reward, cost, terminated, truncated, infos.get("final_obs"))
        episodes.add_final_info(infos)
        if stop is not None and stop():
            return None
    learner.bootstrap(obs)
    return obs


def metrics_row(episodes, update, iteration, env_steps, batch, rollout_s, iteration_s, wall_s):
    """The metrics.csv row (a dict of every column) of an iteration of one process.

    update: the update's figures: lambda, learning_rate, pg_loss, v_loss, c_loss, entropy,
    approx_kl, clipfrac, explained_variance, epochs, seconds and samples_per_second, and maybe
    minibatches, kl_stop, first_ratio_min and first_ratio_max (C++ UpdateStats' names). batch: env
    steps per iteration; the times in seconds (rollout, rollout + update, since the start)."""
    return _train.metrics_row(episodes._s, dict(update), iteration=iteration, env_steps=env_steps, batch=batch,
                              rollout_s=rollout_s, iteration_s=iteration_s, wall_s=wall_s)


def checkpoint_path(out, iteration):
    """checkpoints/iter_NNNNNN.json of `iteration` in run folder `out`."""
    return _train.numbered_checkpoint_path(os.fspath(out), iteration)


def checkpoint_due(iteration, every):
    """True when `iteration` gets a numbered checkpoint (every `every` iterations)."""
    return _train.numbered_checkpoint_due(iteration, every)
