#!/usr/bin/python3
"""Stable-Baselines3 PPO on navenv/Safety-v0 with navenv-train's settings, through
navenv.sb3.VecEnv under VecNormalize; the deterministic policy is scored on the val split every
--eval-every iterations with navenv.evaluate (the paper's metrics, navenv-eval's numbers).

The settings of agent/configs/ppo.json (read through navenv.agent.load_config), translated:
num_envs x rollout_steps -> n_envs x n_steps; num_minibatches -> batch_size; update_epochs ->
n_epochs; learning_rate with anneal_lr -> a linear schedule; gamma, gae_lambda, clip_coef,
ent_coef, max_grad_norm, norm_adv; actor_hidden/critic_hidden -> separate tanh MLPs,
init_log_std -> log_std_init, orthogonal init; norm_obs/obs_clip and norm_reward/reward_clip ->
VecNormalize. Actions are SB3's in [-1, 1], mapped onto the env's bounds as navenv-train maps
its own (navenv.sb3.VecEnv(unit_actions=True)).

Writes <out>/curve.csv (iteration, env steps, training seconds without evaluation, the val
figures, the training episodes' success rate), <out>/model.zip + vecnormalize.pkl and SB3's own
log, <out>/sb3/progress.csv.

Usage: PYTHONPATH=build/release/python:<gymnasium>:<stable-baselines3> /usr/bin/python3 \\
           examples/sb3_ppo.py [--steps 16000000] [--stop-at 90] [--out runs/sb3-ppo]
"""
import argparse
import csv
import os
import sys
import time

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), os.pardir))


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--config", default=os.path.join(ROOT, "agent", "configs", "ppo.json"),
                    help="navenv-train agent config whose settings are translated (default: %(default)s)")
    ap.add_argument("--dataset", default="safety700", help="training dataset: a file or a shipped name")
    ap.add_argument("--eval-dataset", default="safety700", help="dataset whose val split is scored")
    ap.add_argument("--steps", type=int, default=None, help="env steps (default: the config's total_steps)")
    ap.add_argument("--seed", type=int, default=None, help="seed (default: the config's)")
    ap.add_argument("--num-envs", type=int, default=None, help="override the config's num_envs")
    ap.add_argument("--rollout-steps", type=int, default=None, help="override the config's rollout_steps")
    ap.add_argument("--eval-every", type=int, default=5, help="iterations between val evaluations")
    ap.add_argument("--stop-at", type=float, default=None, help="stop once val SR >= this (%%)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (default %(default)s)")
    ap.add_argument("--out", default=os.path.join(ROOT, "runs", "sb3-ppo"), help="run folder")
    return ap.parse_args(argv)


def main(argv=None):
    a = parse_args(argv)
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import VecNormalize

    import navenv
    import navenv.agent
    import navenv.sb3

    cfg, env_cfg = navenv.agent.load_config(a.config, seed=a.seed, total_steps=a.steps)
    for key, val in (("num_envs", a.num_envs), ("rollout_steps", a.rollout_steps)):
        if val is not None:
            cfg[key] = val
    torch.set_num_threads(a.threads)
    n, t = cfg["num_envs"], cfg["rollout_steps"]
    sb3env = navenv.sb3.make_vec_env(a.dataset, n, seed=cfg["seed"], config=env_cfg)
    venv = VecNormalize(sb3env, norm_obs=cfg["norm_obs"], norm_reward=cfg["norm_reward"], clip_obs=cfg["obs_clip"],
                        clip_reward=cfg["reward_clip"], gamma=cfg["gamma"])
    lr = cfg["learning_rate"]
    model = PPO(
        "MlpPolicy", venv, n_steps=t, batch_size=n * t // cfg["num_minibatches"], n_epochs=cfg["update_epochs"],
        learning_rate=(lambda progress: progress * lr) if cfg["anneal_lr"] else lr,
        gamma=cfg["gamma"], gae_lambda=cfg["gae_lambda"], clip_range=cfg["clip_coef"], ent_coef=cfg["ent_coef"],
        vf_coef=0.5, max_grad_norm=cfg["max_grad_norm"], normalize_advantage=cfg["norm_adv"],
        target_kl=cfg["target_kl"] or None, seed=cfg["seed"], device="cpu",
        policy_kwargs=dict(net_arch=dict(pi=list(cfg["actor_hidden"]), vf=list(cfg["critic_hidden"])),
                           activation_fn=torch.nn.Tanh, log_std_init=cfg["init_log_std"], ortho_init=True))

    # SB3's own log (progress.csv) in the run folder, not in a fresh folder of /tmp per run.
    model.set_logger(configure(os.path.join(a.out, "sb3"), ["csv"]))

    def policy(obs):  # the deterministic action, as navenv-eval takes it
        act, _ = model.predict(venv.normalize_obs(obs), deterministic=True)
        return sb3env.env_actions(act)

    os.makedirs(a.out, exist_ok=True)
    out = open(os.path.join(a.out, "curve.csv"), "w", newline="")
    w = csv.writer(out)
    w.writerow(["iteration", "global_step", "train_seconds", "val_success_rate", "val_collision_rate",
                "val_mmc", "val_mean_episode_cost", "train_success_rate"])

    class Log(BaseCallback):
        """The training time without the evaluations, the training episodes' success rate, and
        the val split every eval_every iterations (at the start of the next rollout, so after
        the update); returning False from _on_step stops learn() at --stop-at."""

        def __init__(self):
            super().__init__()
            self.it, self.train_s, self.t0 = 0, 0.0, time.perf_counter()
            self.ok = self.ended = self.logged = 0
            self.stop = False

        def _on_step(self):
            for info, done in zip(self.locals["infos"], self.locals["dones"]):
                if done:
                    self.ended += 1
                    self.ok += info["outcome"] == 1
            return not self.stop

        def _on_rollout_start(self):  # an iteration's update is done (none before the first)
            if self.num_timesteps > 0:
                self.iteration_done(final=False)

        def _on_training_end(self):  # the last update, unless --stop-at cut a rollout short
            if self.num_timesteps > self.logged and not self.stop:
                self.iteration_done(final=True)

        def iteration_done(self, final):
            self.it += 1
            self.train_s += time.perf_counter() - self.t0
            if self.it % a.eval_every == 0 or final:
                self.logged = self.num_timesteps
                r = navenv.evaluate(policy, a.eval_dataset, "val", config=env_cfg)
                train_sr = 100.0 * self.ok / max(1, self.ended)
                w.writerow([self.it, self.num_timesteps, f"{self.train_s:.2f}", f"{r['success_rate']:.2f}",
                            f"{r['collision_rate']:.2f}", "" if r["mmc"] is None else f"{r['mmc']:.4f}",
                            f"{r['mean_episode_cost']:.4f}", f"{train_sr:.2f}"])
                out.flush()
                print(f"sb3_ppo.py: iteration {self.it:5d}  {self.num_timesteps:10d} steps  {self.train_s:8.1f} s  "
                      f"val SR {r['success_rate']:6.2f} %  CR {r['collision_rate']:5.2f} %  train SR {train_sr:5.1f} %",
                      flush=True)
                self.ok = self.ended = 0
                self.stop = a.stop_at is not None and r["success_rate"] >= a.stop_at
            self.t0 = time.perf_counter()

    print(f"sb3_ppo.py: SB3 PPO, {n} envs x {t} steps, {cfg['total_steps']} steps on {a.dataset} -> {a.out}",
          flush=True)
    model.learn(cfg["total_steps"], callback=Log())
    model.save(os.path.join(a.out, "model.zip"))
    venv.save(os.path.join(a.out, "vecnormalize.pkl"))
    out.close()
    venv.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
