#!/usr/bin/python3
"""PPO in CleanRL's single-file layout (ppo_continuous_action.py) over Gymnasium's own vector
wrappers on gymnasium.make_vec("navenv/Safety-v0"): the recipe that takes a CleanRL user where
navenv-train goes. The deterministic policy is scored on the val split every --eval-every
iterations with navenv.evaluate (navenv-eval's numbers).

What it changes from CleanRL's defaults, and why:
- navenv-train's settings (agent/configs/ppo.json): 64 envs x 256 steps, 32 minibatches,
  10 epochs, gamma 0.995, entropy bonus 0.01, 64x64 tanh actor and critic, and its env's time
  weight 0.25 (the spec's 1 leaves safety version 2's detours unlearned; docs/results.md);
- actions in [-1, 1] (RescaleAction, then ClipAction): the steering-rate bound is 0.26 rad/s,
  so CleanRL's unit Gaussian on the physical space spends almost every sample at the clip;
- next-step autoreset (Gymnasium's default, which NormalizeObservation needs): the step after
  an episode's end only starts the next one, so that row is kept out of the losses, and the
  ending row bootstraps a truncation from the obs it returns (the episode's last);
- observations normalised by Gymnasium's NormalizeObservation, clipped at 10, as CleanRL does;
- rewards normalised by each env's discounted return restarted at every episode end
  (NormalizeEpisodeReward below, navenv-train's and SB3's rule): Gymnasium's NormalizeReward
  restarts it at terminations only and carries an episode's last reward (the goal's +200, a
  collision's -20) into the next episode's return;
- the gradient norm clipped per network (actor, critic), as navenv-train clips it, not one norm
  over both.
Without the last two (--reward-norm gymnasium --clip-per-network false, CleanRL's own) seed 1
levels off at 85.7 % val; with one of them alone it stays near 43-57 % for millions of steps;
with both it passes 90 % (docs/results.md, "Gymnasium and SB3 recipes").

Writes <out>/curve.csv (iteration, env steps, training seconds without evaluation, the val
figures, the training episodes' success rate).

Usage: PYTHONPATH=build/release/python:<gymnasium> /usr/bin/python3 examples/cleanrl_ppo.py \\
           [--total-timesteps 16000000] [--stop-at 90] [--out runs/cleanrl-ppo]
"""
import argparse
import csv
import os
import sys
import time
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch
import torch.nn as nn
from gymnasium.wrappers import vector as W
from gymnasium.wrappers.utils import RunningMeanStd
from torch.distributions.normal import Normal

import navenv

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), os.pardir))


@dataclass
class Args:
    env_id: str = "navenv/Safety-v0"
    """the registered navenv id"""
    seed: int = 1
    """seed of the envs' reset, torch and numpy"""
    total_timesteps: int = 16_000_000
    """env steps of the run"""
    learning_rate: float = 3e-4
    """Adam's step, annealed linearly to 0"""
    num_envs: int = 64
    """envs stepped together (one native navenv vector env)"""
    num_steps: int = 256
    """steps per env per rollout"""
    gamma: float = 0.995
    """discount"""
    gae_lambda: float = 0.95
    """GAE's lambda"""
    num_minibatches: int = 32
    """minibatches per epoch"""
    update_epochs: int = 10
    """epochs per rollout"""
    clip_coef: float = 0.2
    """the surrogate's clip"""
    ent_coef: float = 0.01
    """entropy bonus"""
    vf_coef: float = 0.5
    """value loss weight"""
    max_grad_norm: float = 0.5
    """gradient-norm clip"""
    w_time: float = 0.25
    """the env's reward per step spent (reward.w_time; agent/configs/ppo.json's, the spec's default is 1)"""
    reward_norm: str = "episodic"
    """'episodic' (each env's discounted return restarted at every episode end, as navenv-train and SB3's VecNormalize keep it) or 'gymnasium' (Gymnasium's NormalizeReward)"""
    clip_per_network: bool = True
    """clip the actor's and the critic's gradient norms apart (navenv-train's), not together (CleanRL's)"""
    eval_every: int = 5
    """iterations between val evaluations"""
    stop_at: float = None
    """stop once val SR >= this (%)"""
    threads: int = 1
    """torch threads"""
    out: str = os.path.join(ROOT, "runs", "cleanrl-ppo")
    """run folder"""


def parse_args(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    def boolean(text):
        if text.lower() not in ("true", "false", "1", "0"):
            raise argparse.ArgumentTypeError(f"expected true or false, got {text!r}")
        return text.lower() in ("true", "1")

    for name, field in Args.__dataclass_fields__.items():
        kind = {bool: boolean, float: float, int: int}.get(field.type, str)
        ap.add_argument("--" + name.replace("_", "-"), type=kind, default=field.default,
                        help=f"(default {field.default})")
    return Args(**vars(ap.parse_args(argv)))


class NormalizeEpisodeReward(gym.vector.VectorWrapper):
    """Rewards divided by the running std of each env's discounted return, the return restarted
    at every episode end, as navenv-train and SB3's VecNormalize keep it. Gymnasium's
    NormalizeReward restarts it at terminations only, and an episode's last reward (the goal's
    200, the collision's -20) carries into the next episode's return."""

    def __init__(self, env, gamma, epsilon=1e-8):
        super().__init__(env)
        self.gamma, self.epsilon = gamma, epsilon
        self.returns = np.zeros(self.num_envs)
        self.return_rms = RunningMeanStd(shape=())
        self.restarting = np.zeros(self.num_envs, bool)

    def reset(self, **kwargs):
        self.returns[:] = 0
        self.restarting[:] = False
        return self.env.reset(**kwargs)

    def step(self, actions):
        obs, reward, term, trunc, infos = self.env.step(actions)
        live = ~self.restarting  # next-step: a restarting env's row is no step of an episode
        self.returns[live] = self.returns[live] * self.gamma + reward[live]
        self.return_rms.update(self.returns[live])
        self.restarting = term | trunc
        self.returns[self.restarting] = 0
        return obs, reward / np.sqrt(self.return_rms.var + self.epsilon), term, trunc, infos


def make_envs(args):
    envs = gym.make_vec(args.env_id, num_envs=args.num_envs,  # navenv's own vector env, next-step
                        config={"reward": {"w_time": args.w_time}})
    envs = W.RescaleAction(envs, -1.0, 1.0)
    envs = W.ClipAction(envs)
    envs = W.RecordEpisodeStatistics(envs)
    envs = W.NormalizeObservation(envs)
    envs = W.TransformObservation(envs, lambda obs: np.clip(obs, -10, 10))
    if args.reward_norm == "gymnasium":
        envs = W.NormalizeReward(envs, gamma=args.gamma)
    elif args.reward_norm == "episodic":
        envs = NormalizeEpisodeReward(envs, gamma=args.gamma)
    else:
        raise SystemExit(f"cleanrl_ppo.py: --reward-norm {args.reward_norm!r}: expected episodic or gymnasium")
    envs = W.TransformReward(envs, lambda reward: np.clip(reward, -10, 10))
    return envs


def layer_init(layer, std=np.sqrt(2), bias_const=0.0):
    torch.nn.init.orthogonal_(layer.weight, std)
    torch.nn.init.constant_(layer.bias, bias_const)
    return layer


class Agent(nn.Module):
    def __init__(self, obs_dim, act_dim):
        super().__init__()
        self.critic = nn.Sequential(layer_init(nn.Linear(obs_dim, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)),
                                    nn.Tanh(), layer_init(nn.Linear(64, 1), std=1.0))
        self.actor_mean = nn.Sequential(layer_init(nn.Linear(obs_dim, 64)), nn.Tanh(), layer_init(nn.Linear(64, 64)),
                                        nn.Tanh(), layer_init(nn.Linear(64, act_dim), std=0.01))
        self.actor_logstd = nn.Parameter(torch.zeros(1, act_dim))

    def get_value(self, x):
        return self.critic(x)

    def get_action_and_value(self, x, action=None):
        mean = self.actor_mean(x)
        std = torch.exp(self.actor_logstd.expand_as(mean))
        probs = Normal(mean, std)
        if action is None:
            action = probs.sample()
        return action, probs.log_prob(action).sum(1), probs.entropy().sum(1), self.critic(x)


def main(argv=None):
    args = parse_args(argv)
    batch_size = args.num_envs * args.num_steps
    minibatch_size = batch_size // args.num_minibatches
    num_iterations = args.total_timesteps // batch_size
    np.random.seed(args.seed)
    torch.manual_seed(args.seed)
    torch.set_num_threads(args.threads)

    envs = make_envs(args)
    norm = envs  # the NormalizeObservation wrapper, whose statistics the evaluation's policy uses
    while not isinstance(norm, W.NormalizeObservation):
        norm = norm.env
    base = envs.unwrapped
    eval_dataset = base.navenv_spec["dataset"]["path"]
    obs_dim, act_dim = envs.single_observation_space.shape[0], envs.single_action_space.shape[0]
    low, high = base.single_action_space.low, base.single_action_space.high
    agent = Agent(obs_dim, act_dim)
    optimizer = torch.optim.Adam(agent.parameters(), lr=args.learning_rate, eps=1e-5)
    actor_params = list(agent.actor_mean.parameters()) + [agent.actor_logstd]

    def policy(raw_obs):  # the deterministic action on raw observations, as navenv-eval takes it
        o = np.clip((raw_obs - norm.obs_rms.mean) / np.sqrt(norm.obs_rms.var + norm.epsilon), -10, 10)
        with torch.no_grad():
            a = agent.actor_mean(torch.as_tensor(o, dtype=torch.float32)).numpy()
        return low + (np.clip(a, -1, 1) + 1) * 0.5 * (high - low)

    obs = torch.zeros((args.num_steps, args.num_envs, obs_dim))
    actions = torch.zeros((args.num_steps, args.num_envs, act_dim))
    logprobs = torch.zeros((args.num_steps, args.num_envs))
    rewards = torch.zeros((args.num_steps, args.num_envs))
    terms = torch.zeros((args.num_steps, args.num_envs))
    dones = torch.zeros((args.num_steps, args.num_envs))
    valid = torch.zeros((args.num_steps, args.num_envs), dtype=torch.bool)
    values = torch.zeros((args.num_steps, args.num_envs))

    os.makedirs(args.out, exist_ok=True)
    out = open(os.path.join(args.out, "curve.csv"), "w", newline="")
    w = csv.writer(out)
    w.writerow(["iteration", "global_step", "train_seconds", "val_success_rate", "val_collision_rate",
                "val_mmc", "val_mean_episode_cost", "train_success_rate"])
    print(f"cleanrl_ppo.py: {args.env_id}, {args.num_envs} envs x {args.num_steps} steps, {num_iterations} "
          f"iterations -> {args.out}", flush=True)

    global_step, train_s, ok, ended = 0, 0.0, 0, 0
    next_obs, _ = envs.reset(seed=args.seed)
    next_obs = torch.as_tensor(next_obs, dtype=torch.float32)
    restarting = np.zeros(args.num_envs, bool)  # next-step: these envs' next step only resets them
    for iteration in range(1, num_iterations + 1):
        t0 = time.perf_counter()
        optimizer.param_groups[0]["lr"] = (1.0 - (iteration - 1.0) / num_iterations) * args.learning_rate
        for step in range(args.num_steps):
            global_step += args.num_envs
            obs[step] = next_obs
            valid[step] = torch.as_tensor(~restarting)
            with torch.no_grad():
                action, logprob, _, value = agent.get_action_and_value(next_obs)
                values[step] = value.flatten()
            actions[step], logprobs[step] = action, logprob
            next_obs, reward, term, trunc, infos = envs.step(action.numpy())
            done = term | trunc
            rewards[step] = torch.as_tensor(reward, dtype=torch.float32)
            terms[step] = torch.as_tensor(term, dtype=torch.float32)
            dones[step] = torch.as_tensor(done, dtype=torch.float32)
            if done.any():
                ended += int(done.sum())
                ok += int((infos["outcome"][done] == 1).sum())
            restarting = done
            next_obs = torch.as_tensor(next_obs, dtype=torch.float32)

        # GAE. Row t's successor is row t+1's obs (at an episode's end: its last obs, so a
        # truncation bootstraps from it and a termination does not); the chain stops at an end.
        with torch.no_grad():
            next_value = agent.get_value(next_obs).reshape(1, -1)
            advantages = torch.zeros_like(rewards)
            lastgaelam = 0
            for t in reversed(range(args.num_steps)):
                nextvalues = next_value if t == args.num_steps - 1 else values[t + 1]
                delta = rewards[t] + args.gamma * nextvalues * (1.0 - terms[t]) - values[t]
                advantages[t] = lastgaelam = delta + args.gamma * args.gae_lambda * (1.0 - dones[t]) * lastgaelam
            returns = advantages + values

        keep = valid.reshape(-1)
        b_obs = obs.reshape((-1, obs_dim))[keep]
        b_logprobs, b_actions = logprobs.reshape(-1)[keep], actions.reshape((-1, act_dim))[keep]
        b_advantages, b_returns = advantages.reshape(-1)[keep], returns.reshape(-1)[keep]
        n = len(b_obs)
        mb = max(1, n // args.num_minibatches)
        b_inds = np.arange(n)
        for epoch in range(args.update_epochs):
            np.random.shuffle(b_inds)
            for start in range(0, n - mb + 1, mb):
                mb_inds = b_inds[start:start + mb]
                _, newlogprob, entropy, newvalue = agent.get_action_and_value(b_obs[mb_inds], b_actions[mb_inds])
                ratio = (newlogprob - b_logprobs[mb_inds]).exp()
                mb_adv = b_advantages[mb_inds]
                mb_adv = (mb_adv - mb_adv.mean()) / (mb_adv.std() + 1e-8)
                pg_loss = torch.max(-mb_adv * ratio, -mb_adv * torch.clamp(ratio, 1 - args.clip_coef,
                                                                            1 + args.clip_coef)).mean()
                v_loss = 0.5 * ((newvalue.view(-1) - b_returns[mb_inds]) ** 2).mean()
                loss = pg_loss - args.ent_coef * entropy.mean() + v_loss * args.vf_coef
                optimizer.zero_grad()
                loss.backward()
                # One norm per network, as navenv-train clips: with CleanRL's single norm over
                # both, the critic's large gradients shrink the actor's step.
                if args.clip_per_network:
                    nn.utils.clip_grad_norm_(actor_params, args.max_grad_norm)
                    nn.utils.clip_grad_norm_(agent.critic.parameters(), args.max_grad_norm)
                else:
                    nn.utils.clip_grad_norm_(agent.parameters(), args.max_grad_norm)
                optimizer.step()
        train_s += time.perf_counter() - t0

        if iteration % args.eval_every == 0:
            r = navenv.evaluate(policy, eval_dataset, "val")
            train_sr = 100.0 * ok / max(1, ended)
            w.writerow([iteration, global_step, f"{train_s:.2f}", f"{r['success_rate']:.2f}",
                        f"{r['collision_rate']:.2f}", "" if r["mmc"] is None else f"{r['mmc']:.4f}",
                        f"{r['mean_episode_cost']:.4f}", f"{train_sr:.2f}"])
            out.flush()
            print(f"cleanrl_ppo.py: iteration {iteration:5d}  {global_step:10d} steps  {train_s:8.1f} s  "
                  f"val SR {r['success_rate']:6.2f} %  CR {r['collision_rate']:5.2f} %  train SR {train_sr:5.1f} %",
                  flush=True)
            ok = ended = 0
            if args.stop_at is not None and r["success_rate"] >= args.stop_at:
                break
    torch.save(agent.state_dict(), os.path.join(args.out, "agent.pt"))
    out.close()
    envs.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
