"""navenv.evaluate: any Python policy scored with the paper's metrics (spec section 9), the
numbers navenv-eval prints for the same actions: every task of a split once, SR, CR, timeout
rate, MMC (mean over the successful episodes of the episode's smallest clearance) and mean
episode cost, for the split, per map and per task."""
import numpy as np

from .train import EpisodeStats
from .vector import AutoresetMode, make_vec

OUTCOMES = ("none", "success", "collision", "timeout")


def _summary(results):
    """navenv-eval's figures of a set of tasks, summed by the same EpisodeStats."""
    ep = EpisodeStats()
    ep.add([OUTCOMES.index(r["outcome"]) for r in results], [r["length"] for r in results],
           [r["return"] for r in results], [r["episode_cost"] for r in results],
           [r["episode_min_clearance"] for r in results])
    return {"tasks": ep.episodes, "success_rate": ep.success_rate(), "collision_rate": ep.collision_rate(),
            "timeout_rate": ep.timeout_rate(), "mmc": ep.mmc() if ep.success else None,
            "mean_episode_cost": ep.mean_cost(), "mean_return": ep.mean_return()}


def evaluate(policy, dataset, split="val", config=None, num_envs=64):
    """Runs `policy` on every task of `split` of `dataset` (a path or a shipped dataset's name)
    once and scores it.

    policy: a function from an observation batch (n, obs_dim) float32 to actions (n, 2) in
    physical units (for the paper's metrics, the deterministic action: for a navenv policy file,
    navenv.agent.read_policy(path).act_mean). config: the env config (dict or file; a policy
    file's meta["env_config"] for the env it was trained on). num_envs: envs stepped together
    (env i runs tasks i, i + num_envs, ...; the numbers do not depend on it).

    Returns a dict with the keys of `navenv-eval --json`: tasks, success_rate, collision_rate,
    timeout_rate (in %), mmc (m, None without a success), mean_episode_cost, mean_return,
    per_map (one dict of those per map, with "map"), per_task (task, map, outcome, length,
    return, episode_cost, episode_min_clearance)."""
    probe = make_vec(dataset, 1, split=split, order="ordered", config=config)
    maps = list(probe._core.task_maps)
    probe.close()
    n = len(maps)
    envs = make_vec(dataset, min(int(num_envs), n), split=split, order="ordered", config=config,
                    autoreset_mode=AutoresetMode.NEXT_STEP)
    results = [None] * n
    remaining = n
    # Env i runs tasks i, i + N, ... (mod n): each needs ceil(n / N) episodes at most.
    limit = (n // envs.num_envs + 2) * envs.navenv_spec["max_episode_steps"]
    try:
        obs, _ = envs.reset()
        for _ in range(limit):
            actions = np.asarray(policy(obs), dtype=np.float32)
            obs, _, term, trunc, infos = envs.step(actions)
            for i in np.flatnonzero(term | trunc):
                task = int(infos["task_id"][i])
                if results[task] is not None:
                    continue
                results[task] = {"task": task, "map": maps[task], "outcome": OUTCOMES[infos["outcome"][i]],
                                 "length": int(infos["episode_length"][i]),
                                 "return": float(infos["episode_return"][i]),
                                 "episode_cost": float(infos["episode_cost"][i]),
                                 "episode_min_clearance": float(infos["episode_min_clearance"][i])}
                remaining -= 1
            if remaining == 0:
                break
    finally:
        envs.close()
    if remaining:
        raise RuntimeError(f"evaluate: {remaining} of {n} tasks had not finished after {limit} steps")
    out = _summary(results)
    out["per_map"] = [{"map": m, **_summary([r for r in results if r["map"] == m])}
                      for m in sorted(set(maps))]
    out["per_task"] = results
    return out
