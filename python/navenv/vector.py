"""navenv.VectorEnv: N navigation envs behind Gymnasium's VectorEnv contract (1.x, same-step
autoreset), in this process (make_vec) or in a navenv-server (connect). The arrays come from
the C++ side (navenv._env) and the names of the step fields from its table
(NAVENV_STEP_FIELDS); docs/python.md describes the API."""
import json
import os

import numpy as np

from . import _env
from .spaces import Box

ServerError = _env.ServerError

try:
    from gymnasium.vector import AutoresetMode
    SAME_STEP = AutoresetMode.SAME_STEP
except ImportError:
    SAME_STEP = "SameStep"  # the value of gymnasium.vector.AutoresetMode.SAME_STEP

# The step fields that the VectorEnv returns under names of its own; every other field of the
# table goes into infos under its own name (cost, env_id, task_id, min_clearance, ...).
_OWN = {"obs", "final_obs", "reward", "terminated", "truncated"}
_EPISODE = {"episode_return": "r", "episode_cost": "c", "episode_length": "l", "outcome": "outcome",
            "episode_min_clearance": "min_clearance"}
STEP_FIELDS = tuple(f[0] for f in _env.step_fields())
INFO_FIELDS = tuple(n for n in STEP_FIELDS if n not in _OWN and n not in _EPISODE)
_INFO_MASKS = tuple("_" + n for n in INFO_FIELDS)
_MAX_SEED = 2**64 - 1


class _Views:
    """The arrays of one row range (a group, or all envs) as the VectorEnv hands them out."""

    def __init__(self, fields):
        self.actions = fields["actions"]
        self.obs = fields["obs"]
        self.final_obs = fields["final_obs"]
        self.reward = fields["reward"]
        self.terminated = fields["terminated"].view(np.bool_)
        self.truncated = fields["truncated"].view(np.bool_)
        self.info = tuple((n, fields[n]) for n in INFO_FIELDS)
        self.episode = tuple((short, fields[n]) for n, short in _EPISODE.items())
        self._pack()

    def _pack(self):
        # What copy=True copies, in one call each: every step, and where episodes ended.
        self.rows = len(self.obs)
        self.per_step = (self.obs, self.reward, self.terminated, self.truncated, *(a for _, a in self.info))
        self.ended = (self.final_obs, *(a for _, a in self.episode))

    @staticmethod
    def concatenate(parts):
        v = _Views.__new__(_Views)
        for k in ("actions", "obs", "final_obs", "reward", "terminated", "truncated"):
            setattr(v, k, np.concatenate([getattr(p, k) for p in parts]))
        v.info = tuple((n, np.concatenate([p.info[i][1] for p in parts]))
                       for i, n in enumerate(INFO_FIELDS))
        v.episode = tuple((s, np.concatenate([p.episode[i][1] for p in parts]))
                          for i, s in enumerate(_EPISODE.values()))
        v._pack()
        return v


class VectorEnv:
    """num_envs navigation envs, stepped together (step) or by group (send/recv).

    Made by navenv.make_vec (in this process) or navenv.connect (a navenv-server). With
    copy=False the arrays returned are views of the env's own buffers (or of the server's shared
    memory): valid until the next reset/step of the same rows (send of that group), never after
    close(). With copy=True (the default) they are fresh arrays."""

    render_mode = None

    def __init__(self, core, copy=True, where=""):
        # core: navenv._env.InProcess or Remote; where: how repr() names it.
        self._core = core
        self._copy = bool(copy)
        self._where = where
        self.closed = False
        self.num_envs = core.num_envs
        self.spec = json.loads(core.spec_json)
        self.obs_dim, self.action_dim = core.obs_dim, core.action_dim
        low = np.asarray(self.spec["action_low"], np.float32)
        high = np.asarray(self.spec["action_high"], np.float32)
        self.single_observation_space = Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.single_action_space = Box(low, high, (self.action_dim,), np.float32)
        self.observation_space = Box(-np.inf, np.inf, (self.num_envs, self.obs_dim), np.float32)
        self.action_space = Box(np.tile(low, (self.num_envs, 1)), np.tile(high, (self.num_envs, 1)),
                                (self.num_envs, self.action_dim), np.float32)
        self.metadata = {"autoreset_mode": SAME_STEP}
        self.groups = tuple(tuple(g) for g in core.groups)
        self.num_groups = len(self.groups)
        self._group_views = [_Views(core.fields(g)) for g in range(self.num_groups)]
        # One view of all envs where their rows are contiguous (in this process; one group).
        self._all = _Views(core.fields(-1)) if core.contiguous else None

    # ---- Gymnasium's VectorEnv ---------------------------------------------------------------
    @property
    def unwrapped(self):
        return self

    @property
    def copy(self):
        """True if results are fresh arrays, False if they are views (see the class doc)."""
        return self._copy

    def reset(self, seed=None, options=None):
        """New episodes in every env: (obs, infos). reset(seed=S) first gives env i the task
        stream that a VectorEnv made with seed=S gives env i (in this process and over a server
        alike); reset() without a seed goes on with the current streams."""
        if options:
            raise ValueError(f"reset(): options {sorted(options)} are not supported (navenv takes none)")
        self._core.reset(self._seed(seed))
        obs, _, _, _, infos = self._result(*self._all_views(), stepped=False)
        return obs, infos

    def step(self, actions):
        """Steps every env with actions (num_envs, action_dim), physical units, clipped to
        the action bounds: (obs, rewards, terminations, truncations, infos)."""
        self._core.step(self._actions(actions, "step()"))
        return self._result(*self._all_views(), stepped=True)

    def close(self):
        """Ends the envs (over a server: the session, so the server takes its next client).
        Idempotent; views handed out before must not be used after it."""
        if not self.closed:
            self.closed = True
            self._core.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    def __del__(self):
        if not getattr(self, "closed", True):
            try:
                self.close()
            except Exception:  # noqa: BLE001 - interpreter shutdown, server gone
                pass

    def __repr__(self):
        return (f"navenv.VectorEnv({self.num_envs} envs, {self.num_groups} groups, {self._where}, "
                f"copy={self._copy}{', closed' if self.closed else ''})")

    # ---- the group pair ----------------------------------------------------------------------
    def send(self, group, actions):
        """Submits one group's actions (count, action_dim); the group is then in flight until
        recv() returns it. Over a server the step runs there meanwhile; in this process it
        runs here, at once (GIL released)."""
        self._group(group)
        self._core.send(group, self._actions(actions, f"send(group {group})"))

    def recv(self):
        """The next finished group: (group, obs, rewards, terminations, truncations, infos), the
        arrays of that group's rows (envs groups[group][0] ... + count). Groups come back in the
        order they were sent."""
        g = self._core.recv()
        return (g,) + self._result(self._group_views[g], self._copy, stepped=True)

    @property
    def in_flight(self):
        """Groups sent and not yet received."""
        return self._core.pending

    # ---- helpers -----------------------------------------------------------------------------
    def _group(self, group):
        if not isinstance(group, (int, np.integer)) or not 0 <= group < self.num_groups:
            raise ValueError(f"group {group!r} outside [0, {self.num_groups})")
        return self.groups[group]

    def _all_views(self):
        """(views of all envs, whether to copy them): a server's groups are concatenated (one
        copy, so no second one)."""
        if self._all is not None:
            return self._all, self._copy
        return _Views.concatenate(self._group_views), False

    @staticmethod
    def _seed(seed):
        if seed is None:
            return None
        if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"reset(): seed must be an integer in [0, 2**64) (got {seed!r})")
        if not 0 <= int(seed) <= _MAX_SEED:
            raise ValueError(f"reset(): seed {seed} outside [0, 2**64)")
        return int(seed)

    @staticmethod
    def _actions(actions, what):
        a = actions if type(actions) is np.ndarray else np.asarray(actions)
        if a.dtype != np.float32:
            if not np.can_cast(a.dtype, np.float32, "same_kind"):
                raise ValueError(f"{what}: actions of dtype {a.dtype} cannot be cast safely to float32")
            with np.errstate(over="ignore"):  # beyond float32: inf, refused naming the env
                a = a.astype(np.float32)
        return a

    def _result(self, v, copy, stepped):
        if copy:
            obs, rew, term, trunc, *info = _env.copies(v.per_step, v.rows)
            infos = dict(zip(INFO_FIELDS, info))
        else:
            obs, rew, term, trunc = v.obs, v.reward, v.terminated, v.truncated
            infos = dict(v.info)
        if stepped:
            ended = term | trunc
            if ended.any():
                self._add_ended(infos, v, ended)
        return obs, rew, term, trunc, infos

    def _add_ended(self, infos, v, ended):
        if self._copy:  # rows where no episode ended are zero, not stale (copied or concatenated)
            fo, *ep = _env.masked_copies(v.ended, ended)
            infos["final_obs"] = fo
            episode = dict(zip(_EPISODE.values(), ep))
        else:
            infos["final_obs"] = v.final_obs
            episode = dict(v.episode)
        infos["_final_obs"] = ended
        final_info = dict.fromkeys(_INFO_MASKS, ended)
        final_info.update((n, infos[n]) for n in INFO_FIELDS)
        final_info["episode"], final_info["_episode"] = episode, ended
        infos["final_info"], infos["_final_info"] = final_info, ended
        infos["episode"], infos["_episode"] = episode, ended


def _config_args(config):
    """(JSON text, path) for an env config given as a dict, a path or None."""
    if config is None:
        return "", ""
    if isinstance(config, dict):
        return json.dumps(config), ""
    if isinstance(config, (str, os.PathLike)):
        return "", os.fspath(config)
    raise ValueError(f"config must be a dict, a path to a JSON file or None (got {type(config).__name__})")


def _seed_arg(seed):
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= _MAX_SEED:
        raise ValueError(f"seed must be an integer in [0, 2**64) (got {seed!r})")
    return int(seed)


def make_vec(dataset, num_envs, split="train", order="random", seed=0, config=None, copy=True, groups=1):
    """num_envs envs of `dataset` (a dataset JSON file) in this process.

    split: "train" or "val"; order: "random" (each env draws tasks from its own stream of
    `seed`) or "ordered" (env i runs tasks i, i + N, ...); config: the env config as a dict
    or a JSON file (the "env" key of navenv-train's config, navenv-server's --config); copy:
    see VectorEnv; groups: how send/recv split the envs (as navenv-server --groups does).
    Bad arguments and bad files raise ValueError with the loader's message."""
    for nm, val in (("num_envs", num_envs), ("groups", groups)):
        if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
            raise ValueError(f"{nm} must be an integer (got {val!r})")
    config_json, config_path = _config_args(config)
    core = _env.InProcess(os.fspath(dataset), int(num_envs), int(groups), str(split), str(order),
                          _seed_arg(seed), config_json, config_path)
    return VectorEnv(core, copy, "in-process")


def connect(name, timeout=5.0, copy=True):
    """The envs of the running navenv-server `name` (its segment /dev/shm/navenv-NAME), one
    client at a time. Waits up to `timeout` seconds for it to appear or be free, and as long for
    any one answer later: a server that died, shut down or stopped answering raises
    navenv.ServerError naming it."""
    return VectorEnv(_env.Remote(str(name), float(timeout)), copy, f"server '{name}'")
