"""The Gymnasium ids navenv registers on import (when Gymnasium can be imported):
navenv/Safety-v0 (the safety map: safety700's 700 training tasks, its 35 val tasks with
split="val") and navenv/POLAMP12-v0 (the twelve POLAMP maps, polamp12), and their tasks with
moving obstacles, navenv/SafetyDynamic-v0 (safety-dynamic) and navenv/POLAMP12Dynamic-v0
(polamp12-dynamic; config={"episode": {"observe_moving": 3}} describes the three nearest in the
observation, as agent/configs/ppo-dynamic.json trains). gymnasium.make(id)
gives navenv.Env, gymnasium.make_vec(id, num_envs=N) the native navenv.VectorEnv (its
vector_entry_point), both with the kwargs dataset=, split=, config= (env config), seed=."""

IDS = {"navenv/Safety-v0": "safety700", "navenv/POLAMP12-v0": "polamp12",
       "navenv/SafetyDynamic-v0": "safety-dynamic", "navenv/POLAMP12Dynamic-v0": "polamp12-dynamic"}


def register_envs():
    """Registers IDS with Gymnasium (once; a no-op for ids already registered)."""
    from gymnasium.envs.registration import register, registry
    for env_id, dataset in IDS.items():
        if env_id not in registry:
            register(id=env_id, entry_point="navenv.env:Env", vector_entry_point="navenv.vector:_make_vec_entry",
                     kwargs={"dataset": dataset})
