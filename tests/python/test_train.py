"""Tests of navenv.train (python/src/train_module.cpp, python/navenv/train.py): the run folder,
the episode sums, the rollout, the metrics row and the checkpoint schedule through the C++ code
navenv-train runs."""
import math
import os

import numpy as np
import pytest

from conftest import SKIP_REASON, SOURCE_DIR

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402
import navenv.agent  # noqa: E402
import navenv.train as train  # noqa: E402

SAFETY = os.path.join(SOURCE_DIR, "datasets", "safety.json")
UPDATE = {"lambda": 0.5, "learning_rate": 3e-4, "pg_loss": -0.01, "v_loss": 0.2, "c_loss": 0.0, "entropy": 2.5,
          "approx_kl": 0.004, "clipfrac": 0.1, "explained_variance": 0.9, "epochs": 10, "seconds": 0.25,
          "samples_per_second": 40000.0, "minibatches": 40, "kl_stop": False}


def test_episode_stats_by_hand():
    ep = train.EpisodeStats()
    assert ep.episodes == 0 and math.isnan(ep.success_rate()) and math.isnan(ep.mmc())
    # Row 0 did not end (outcome none); row 3 is masked out.
    ep.add([0, 1, 2, 1], [0, 10, 4, 20], [9, 5, -3, 7], [9, 1, 2, 0], [9, 0.5, 0.0, 0.75], mask=[1, 1, 1, 0])
    assert (ep.episodes, ep.success, ep.collision, ep.timeout) == (2, 1, 1, 0)
    assert ep.mean_return() == 1.0 and ep.mean_cost() == 1.5 and ep.mean_length() == 7.0
    assert ep.success_rate() == 50.0 and ep.mmc() == 0.5 and ep.mean_min_clearance() == 0.25


def test_episode_stats_refuse_bad_rows():
    ep = train.EpisodeStats()
    with pytest.raises(ValueError, match="differ in length"):
        ep.add([1, 1], [1], [0, 0], [0, 0], [0, 0])
    with pytest.raises(ValueError, match="outcome 7 in row 0"):
        ep.add([7], [1], [0], [0], [0])


def test_run_folder_refuses_replaces_and_locks(tmp_path):
    out = str(tmp_path / "run")
    with train.RunFolder(out, env_config={"frame_stack": 4}) as f:
        assert os.path.isdir(os.path.join(out, "checkpoints")) and os.path.exists(f.file("env_config.json"))
        with pytest.raises(ValueError, match="is in use"):
            train.RunFolder(out, "overwrite")
        (tmp_path / "run" / "metrics.csv").write_text("x")
    with pytest.raises(ValueError, match="holds an earlier run .metrics.csv.; give --overwrite"):
        train.RunFolder(out)
    train.RunFolder(out, "overwrite").close()
    assert not os.path.exists(os.path.join(out, "metrics.csv"))
    with pytest.raises(ValueError, match="earlier must be one of"):
        train.RunFolder(out, "keep")


def test_metrics_row_has_every_column_and_writes():
    ep = train.EpisodeStats()
    ep.add([1, 3], [10, 30], [5, 1], [1, 3], [0.5, 1.0])
    row = train.metrics_row(ep, UPDATE, iteration=3, env_steps=3000, batch=1000, rollout_s=0.5, iteration_s=1.0,
                            wall_s=4.0)
    assert list(row) == [c.name for c in navenv.agent.METRICS_COLUMNS]
    assert row["episodes"] == 2 and row["success_rate"] == 50.0 and row["timeout_rate"] == 50.0
    assert row["mean_episode_cost"] == 2.0 and row["mean_min_clearance"] == 0.75
    assert row["steps_per_s"] == 1000.0 and row["rollout_steps_per_s"] == 2000.0 and row["update_s"] == 0.25
    assert row["world_size"] == 1 and row["rank_steps_per_s_min"] == row["rank_steps_per_s_max"] == 1000.0
    assert row["lambda"] == 0.5 and row["epochs"] == 10 and row["update_samples_per_s"] == 40000.0
    navenv.agent.metrics_csv_row(row)  # a complete row
    empty = train.metrics_row(train.EpisodeStats(), UPDATE, iteration=1, env_steps=1, batch=1, rollout_s=1,
                              iteration_s=1, wall_s=1)
    assert math.isnan(empty["success_rate"]) and empty["episodes"] == 0


def test_metrics_row_refuses_a_wrong_update():
    ep = train.EpisodeStats()
    with pytest.raises(ValueError, match="missing 'entropy'"):
        train.metrics_row(ep, {k: v for k, v in UPDATE.items() if k != "entropy"}, iteration=1, env_steps=1,
                          batch=1, rollout_s=1, iteration_s=1, wall_s=1)
    with pytest.raises(ValueError, match="unknown key 'samples_per_s'"):
        train.metrics_row(ep, {**UPDATE, "samples_per_s": 1.0}, iteration=1, env_steps=1, batch=1, rollout_s=1,
                          iteration_s=1, wall_s=1)


def test_checkpoint_schedule():
    assert train.checkpoint_path("runs/x", 12) == os.path.join("runs/x", "checkpoints", "iter_000012.json")
    assert [i for i in range(1, 10) if train.checkpoint_due(i, 4)] == [4, 8]


class _Recorder:
    """A learner that drives straight ahead and records what the rollout hands it."""

    def __init__(self):
        self.steps = self.bootstraps = 0
        self.costs = []

    def act_step(self, obs):
        return np.tile(np.array([1.0, 0.0], np.float32), (len(obs), 1))

    def record(self, reward, cost, terminated, truncated, final_obs):
        self.steps += 1
        self.costs.append(np.array(cost))

    def bootstrap(self, obs):
        self.bootstraps += 1


def test_rollout_steps_records_and_counts_episodes():
    envs = navenv.make_vec(SAFETY, 4, seed=3, autoreset_mode="same-step")
    try:
        obs, _ = envs.reset(seed=3)
        learner, ep = _Recorder(), train.EpisodeStats()
        nxt = train.rollout(envs, learner, 300, obs, ep)
        assert nxt is not None and nxt.shape == obs.shape
        assert learner.steps == 300 and learner.bootstraps == 1
        assert ep.episodes > 0  # driving straight ahead ends episodes within 300 steps
        stopped = train.rollout(envs, _Recorder(), 300, nxt, train.EpisodeStats(), stop=lambda: True)
        assert stopped is None
    finally:
        envs.close()


def test_training_envs_open_as_navenv_train_does():
    cfg, env_cfg = navenv.agent.load_config(os.path.join(SOURCE_DIR, "agent", "configs", "ppo.json"))
    cfg = {**cfg, "num_envs": 4, "groups": 2}
    with train.TrainingEnvs(SAFETY, cfg, env_cfg, in_process=True) as src:
        assert src.backend == "in-process" and src.envs.num_envs == 4
    with train.TrainingEnvs(SAFETY, cfg, env_cfg) as src:
        assert src.backend == "spawn-server" and src.envs.navenv_spec["autoreset"] == "same-step"
    with navenv.spawn_server(SAFETY, 4, groups=2, split="val", order="ordered", autoreset_mode="same-step") as srv:
        with pytest.raises(ValueError, match="serves the val split with autoreset same-step"):
            train.TrainingEnvs(SAFETY, cfg, env_cfg, server=srv.name)
