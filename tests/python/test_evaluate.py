"""navenv.evaluate scores a Python policy with the paper's metrics: on the committed policies
(their deterministic actions through navenv.agent.read_policy) it gives exactly the numbers
navenv-eval gives, for the split, per map and per task."""
import json
import os
import subprocess

import numpy as np
import pytest

from conftest import BIN_DIR, SAFETY, SKIP_REASON, SOURCE_DIR

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402
import navenv.agent  # noqa: E402

POLICIES = os.path.join(SOURCE_DIR, "agent", "policies")
POLAMP12 = os.path.join(SOURCE_DIR, "datasets", "polamp12.json")
SAFETY_DYNAMIC = os.path.join(SOURCE_DIR, "datasets", "safety-dynamic.json")


@pytest.mark.parametrize("policy, dataset", [("ppo-safety", SAFETY), ("lppo-safety", SAFETY),
                                             ("ppo-safety-torch", SAFETY), ("ppo-polamp12", POLAMP12),
                                             ("lppo-polamp12", POLAMP12), ("ppo-safety-polamp", SAFETY),
                                             ("lppo-safety-polamp", SAFETY), ("ppo-safety-dynamic", SAFETY_DYNAMIC),
                                             ("lppo-safety-dynamic", SAFETY_DYNAMIC)])
def test_evaluate_gives_navenv_eval_numbers(policy, dataset):
    path = os.path.join(POLICIES, policy + ".json")
    cpp = json.loads(subprocess.run([os.path.join(BIN_DIR, "navenv-eval"), "--policy", path, "--dataset", dataset,
                                     "--split", "val", "--json"], check=True, capture_output=True, text=True).stdout)
    p = navenv.agent.read_policy(path)
    ours = navenv.evaluate(p.act_mean, dataset, "val", config=p.meta.get("env_config"), num_envs=48)
    # Under the reference's beam collision test navenv-eval adds the exact contacts (contact_rate, a
    # per-task "contact"), and with moving obstacles where the collisions came from and the distance
    # kept from them, which no step field carries to Python: the rest must agree.
    for t in cpp["per_task"]:
        for k in ("contact", "moving_collision", "min_moving_distance"):
            t.pop(k, None)
    for k in ("tasks", "success_rate", "collision_rate", "timeout_rate", "mmc", "mean_episode_cost", "mean_return",
              "per_map", "per_task"):
        assert ours[k] == cpp[k], k


def test_evaluate_numbers_do_not_depend_on_the_batch():
    p = navenv.agent.read_policy(os.path.join(POLICIES, "ppo-safety.json"))
    a = navenv.evaluate(p.act_mean, "safety", "val", num_envs=1)
    assert a == navenv.evaluate(p.act_mean, "safety", "val", num_envs=35)
    assert a["tasks"] == 35 and len(a["per_task"]) == 35 and [t["task"] for t in a["per_task"]] == list(range(35))


def test_evaluate_any_policy_and_its_errors():
    # A policy of our own: straight ahead at walking pace (stops at 0.5 m/s).
    def creep(obs):
        a = np.zeros((len(obs), 2), np.float32)
        a[:, 0] = np.where(obs[:, 45] < 0.5, 1.0, 0.0)  # frame field 6: v
        return a
    r = navenv.evaluate(creep, "safety", "val")
    assert r["tasks"] == 35 and r["success_rate"] + r["collision_rate"] + r["timeout_rate"] == pytest.approx(100)
    assert {t["outcome"] for t in r["per_task"]} <= {"success", "collision", "timeout"}

    def broken(obs):
        return np.full((len(obs), 2), np.nan, np.float32)
    with pytest.raises(ValueError, match="non-finite action"):
        navenv.evaluate(broken, "safety", "val")
