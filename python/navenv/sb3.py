"""navenv.sb3: the native vector env as a Stable-Baselines3 VecEnv (stable_baselines3.common.
vec_env.VecEnv), in this process or over a navenv-server, so SB3's algorithms, VecNormalize and
VecMonitor drive it without a DummyVecEnv of single envs. Importing it needs
Stable-Baselines3 (>= 2.0).

    from navenv.sb3 import make_vec_env
    venv = VecNormalize(make_vec_env("safety700", num_envs=64, seed=1))
    PPO("MlpPolicy", venv).learn(1_000_000)

Each env's info is a dict of the step's info fields (navenv.INFO_FIELDS; where an episode
ended, the ended step's, with navenv.END_FIELDS, "terminal_observation",
"TimeLimit.truncated" and Monitor's "episode" {r, l, t}), as SB3's DummyVecEnv over Monitor
gives them."""
import time

import numpy as np
from stable_baselines3.common.vec_env import VecEnv as _SB3VecEnv

from .vector import END_FIELDS, INFO_FIELDS, RESET_FIELDS, AutoresetMode, make_vec


class VecEnv(_SB3VecEnv):
    """An SB3 VecEnv over `envs`, a navenv.VectorEnv in same-step autoreset mode (SB3's):
    navenv.make_vec(..., autoreset_mode="same-step"), or navenv.connect(name) to a
    navenv-server started with --autoreset same-step (its default). It owns `envs` (close()
    closes it). Per-env seeds (seed(S): env i gets S + i at the next reset) are Gymnasium's, as
    navenv.VectorEnv.reset(seed=) takes them.

    unit_actions=True (the default, as SB3 recommends): the action space is [-1, 1]^2, mapped
    affinely to the env's physical bounds after clipping to [-1, 1] (what navenv-train's
    learner does with its actions); False: the env's physical action space."""

    def __init__(self, envs, unit_actions=True):
        mode = envs.metadata["autoreset_mode"]
        if mode is not AutoresetMode.SAME_STEP:
            raise ValueError(f"navenv.sb3.VecEnv needs a same-step vector env (SB3's autoreset), got {mode}: "
                             "make it with autoreset_mode='same-step' (or navenv-server --autoreset same-step)")
        self.envs = envs
        self.unit_actions = bool(unit_actions)
        self._actions = None
        self._t0 = time.time()
        low, high = envs.single_action_space.low, envs.single_action_space.high
        self._mid, self._half = (high + low) / 2, (high - low) / 2
        space = envs.single_action_space
        if self.unit_actions:
            space = type(space)(-1.0, 1.0, space.shape, np.float32)
        super().__init__(envs.num_envs, envs.single_observation_space, space)

    # ---- SB3's VecEnv --------------------------------------------------------------------------
    def reset(self):
        seeds = None if all(s is None for s in self._seeds) else list(self._seeds)
        if any(self._options):
            raise ValueError(f"navenv.sb3.VecEnv: reset options {self._options} are not supported")
        obs, infos = self.envs.reset(seed=seeds)
        self.reset_infos = _rows(infos, RESET_FIELDS, self.num_envs)
        self._reset_seeds()
        self._reset_options()
        return obs

    def env_actions(self, actions):
        """The physical actions the env takes for actions of this VecEnv's action space."""
        if not self.unit_actions:
            return actions
        return self._mid + np.clip(np.asarray(actions, np.float32), -1.0, 1.0) * self._half

    def step_async(self, actions):
        self._actions = self.env_actions(actions)

    def step_wait(self):
        obs, rewards, term, trunc, infos = self.envs.step(self._actions)
        dones = term | trunc
        out = _rows(infos, INFO_FIELDS, self.num_envs)
        for info, t in zip(out, (trunc & ~term).tolist()):  # as DummyVecEnv sets it, every step
            info["TimeLimit.truncated"] = t
        if "final_info" in infos:
            fin, final_obs = infos["final_info"], infos["final_obs"]
            ended = np.flatnonzero(dones)
            t = round(time.time() - self._t0, 6)
            cols = {n: fin[n][ended].tolist() for n in INFO_FIELDS + END_FIELDS}
            new_tasks = infos["task_id"][ended].tolist()
            for k, i in enumerate(ended):
                info = {n: cols[n][k] for n in cols}
                info["terminal_observation"] = final_obs[i]
                info["TimeLimit.truncated"] = out[i]["TimeLimit.truncated"]
                info["episode"] = {"r": info["episode_return"], "l": info["episode_length"], "t": t}
                out[i] = info
                self.reset_infos[i] = {"task_id": new_tasks[k]}
        return obs, rewards, dones, out

    def close(self):
        self.envs.close()

    def get_attr(self, attr_name, indices=None):
        """The attribute of the vector env, for each env asked (navenv's envs share them)."""
        value = getattr(self.envs, attr_name)
        return [value for _ in self._get_indices(indices)]

    def set_attr(self, attr_name, value, indices=None):
        if len(list(self._get_indices(indices))) != self.num_envs:
            raise ValueError(f"navenv.sb3.VecEnv.set_attr('{attr_name}'): navenv's envs share their attributes; "
                             "set it for all of them (indices=None)")
        setattr(self.envs, attr_name, value)

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        """Calls the vector env's method once; its result stands for each env asked."""
        result = getattr(self.envs, method_name)(*method_args, **method_kwargs)
        return [result for _ in self._get_indices(indices)]

    def env_is_wrapped(self, wrapper_class, indices=None):
        # The envs are C++ envs, not Gymnasium envs: no Gymnasium wrapper is inside.
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return [None for _ in range(self.num_envs)]

    def __repr__(self):
        return f"navenv.sb3.VecEnv({self.envs!r})"


def _rows(infos, names, n):
    """One info dict per env: the keys of `names` whose mask is set for that env."""
    cols = [(k, infos[k].tolist(), infos["_" + k]) for k in names if k in infos]
    full = [(k, v) for k, v, m in cols if m.all()]
    part = [(k, v, m) for k, v, m in cols if not m.all()]
    out = [{k: v[i] for k, v in full} for i in range(n)]
    for k, v, m in part:
        for i in np.flatnonzero(m):
            out[i][k] = v[i]
    return out


def make_vec_env(dataset, num_envs, seed=0, split="train", config=None, order="random", unit_actions=True):
    """VecEnv(navenv.make_vec(dataset, num_envs, ..., autoreset_mode="same-step")): the SB3 vector
    env of a dataset (a path or a shipped dataset's name) in this process."""
    return VecEnv(make_vec(dataset, num_envs, split=split, order=order, seed=seed, config=config,
                           autoreset_mode=AutoresetMode.SAME_STEP), unit_actions=unit_actions)
