"""navenv.VectorEnv: N navigation envs as a Gymnasium vector env (a gymnasium.vector.VectorEnv
when Gymnasium >= 1.0 can be imported), in this process (make_vec) or in a navenv-server
(connect). The arrays come from the C++ side (navenv._env); the names of the step fields, and
where a Gymnasium env reports each, from its table (NAVENV_STEP_FIELDS). docs/python.md
describes the API."""
import enum
import functools
import json
import os

import numpy as np

from . import _env
from .datasets import dataset_path, nonempty_path
from .spaces import HAVE_GYMNASIUM, Box

ServerError = _env.ServerError

if HAVE_GYMNASIUM:
    import gymnasium
    from gymnasium.utils import seeding as _seeding
    _Base = gymnasium.vector.VectorEnv
else:
    _seeding = None
    _Base = object

try:
    from gymnasium.vector import AutoresetMode  # Gymnasium 1.1 and later
except ImportError:
    class AutoresetMode(enum.Enum):
        """Gymnasium's gymnasium.vector.AutoresetMode (1.1+), for older or no Gymnasium."""
        NEXT_STEP = "NextStep"
        SAME_STEP = "SameStep"
        DISABLED = "Disabled"

# The C++ names of the modes (VecEnv's AutoresetMode, navenv-server --autoreset).
_MODE_NAMES = {AutoresetMode.NEXT_STEP: "next-step", AutoresetMode.SAME_STEP: "same-step",
               AutoresetMode.DISABLED: "disabled"}
_MODES = {**{m.value: m for m in _MODE_NAMES}, **{n: m for m, n in _MODE_NAMES.items()}}
# _env.StepResult's codes of the modes.
_MODE_CODES = {AutoresetMode.NEXT_STEP: 0, AutoresetMode.SAME_STEP: 1, AutoresetMode.DISABLED: 2}

# The step-field table, with the column that says where a Gymnasium env reports each field.
_TABLE = tuple(_env.step_fields())  # (name, dtype, width, info, meaning)
STEP_FIELDS = tuple(f[0] for f in _TABLE)
_KIND = {f[0]: f[3] for f in _TABLE}
# The keys of a step's info, in table order (a reset's info has the `reset` ones only), and
# those added where an episode ended.
INFO_FIELDS = tuple(n for n in STEP_FIELDS if _KIND[n] in ("reset", "step", "flag"))
RESET_FIELDS = tuple(n for n in STEP_FIELDS if _KIND[n] == "reset")
END_FIELDS = tuple(n for n in STEP_FIELDS if _KIND[n] == "end")
_STEP_ONLY = tuple(n for n in INFO_FIELDS if _KIND[n] != "reset")
# Where _env.StepResult finds them among the info arrays.
_STEP_ONLY_AT = tuple(INFO_FIELDS.index(n) for n in _STEP_ONLY)
_RESET_AT = tuple(INFO_FIELDS.index(n) for n in RESET_FIELDS)
# The value a reset field has in the env now, after any autoreset: the vector's own column.
# (task_id names the task of the step, which for an episode that ended is the old one.)
_NOW = {"task_id": "next_task_id"}
assert set(_NOW) == set(RESET_FIELDS), "a new `reset` step field needs its column here"
_MAX_SEED = 2**64 - 1
_FLOAT32 = np.dtype(np.float32)
# The most envs one VecEnv takes (the C++ env config's kMaxEnvs): make_vec and spawn_server check
# it before any C++ allocation.
MAX_ENVS = _env.MAX_ENVS


def _one_call(what):
    """Runs the method with the env's core claimed for this thread (Core.enter): a call from
    another thread meanwhile is refused with RuntimeError, so that no step rewrites the buffers
    another thread's call is reading, and no close frees them (docs/python.md, Threads)."""
    def wrap(method):
        @functools.wraps(method)
        def call(self, *args, **kwargs):
            core = self._core
            core.enter(what)
            try:
                return method(self, *args, **kwargs)
            finally:
                core.leave()
        return call
    return wrap


def parse_autoreset_mode(mode):
    """The AutoresetMode of `mode`: an AutoresetMode, its value ("NextStep", ...) or the
    C++ name ("next-step", "same-step", "disabled")."""
    if isinstance(mode, AutoresetMode):
        return mode
    if isinstance(mode, enum.Enum):
        mode = mode.value
    if isinstance(mode, str) and mode in _MODES:
        return _MODES[mode]
    raise ValueError(f"autoreset_mode {mode!r}: expected one of {sorted(_MODES)} or an AutoresetMode")


def _read_only(a):
    a.flags.writeable = False
    return a


class _Views:
    """The arrays of one row range (a group, or all envs) as the VectorEnv reads them."""

    def __init__(self, fields):
        self.f = {n: (a.view(np.bool_) if _KIND.get(n) in ("flag", "own") and a.dtype == np.uint8 else a)
                  for n, a in fields.items()}
        self._pack()

    def _pack(self):
        f = self.f
        self.rows = len(f["obs"])
        # What one step hands out, in one C++ copy: the tuple values, then the step's info.
        self.per_step = (f["obs"], f["reward"], f["terminated"], f["truncated"],
                         *(f[_NOW.get(n, n)] for n in INFO_FIELDS))
        self.final = (f["final_obs"], *(f[n] for n in INFO_FIELDS), *(f[n] for n in END_FIELDS))
        self.end = tuple(f[n] for n in END_FIELDS)
        self.now = tuple(f[_NOW[n]] for n in RESET_FIELDS)
        # What StepResult reads for the step's flags: did an episode end, did an env restart.
        self.flag_arrays = (f["terminated"].view(np.uint8), f["truncated"].view(np.uint8), f["elapsed_step"])

    @staticmethod
    def concatenate(parts):
        v = _Views.__new__(_Views)
        v.f = {n: np.concatenate([p.f[n] for p in parts]) for n in parts[0].f}
        v._pack()
        return v


def _seed_list(seed, n):
    """Gymnasium's per-env seeds: None (none), an int S (env i: S + i) or a list of n entries
    (each an int or None) -> (uint64 seeds, bool seeded) or None."""
    if seed is None:
        return None
    if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
        if not 0 <= int(seed) <= _MAX_SEED - (n - 1):
            raise ValueError(f"reset(): seed {seed} outside [0, 2**64 - {n}] (env i gets seed + i)")
        return np.arange(n, dtype=np.uint64) + np.uint64(int(seed)), np.ones(n, np.bool_)
    if isinstance(seed, (list, tuple, np.ndarray)):
        if len(seed) != n:
            raise ValueError(f"reset(): {len(seed)} seeds for {n} envs (one per env, or an int)")
        out, seeded = np.zeros(n, np.uint64), np.zeros(n, np.bool_)
        for i, s in enumerate(seed):
            if s is None:
                continue
            if isinstance(s, (bool, np.bool_)) or not isinstance(s, (int, np.integer)) or not 0 <= int(s) <= _MAX_SEED:
                raise ValueError(f"reset(): seed of env {i} must be None or an integer in [0, 2**64) (got {s!r})")
            out[i], seeded[i] = int(s), True
        return out, seeded
    raise ValueError(f"reset(): seed must be None, an integer or a list of {n} seeds (got {type(seed).__name__})")


def _reset_mask(options, n):
    """The reset_mask of reset()'s options (a bool array of n entries), or None."""
    if not options:
        return None
    if not isinstance(options, dict):
        raise ValueError(f"reset(): options must be a dict (got {type(options).__name__})")
    unknown = sorted(set(options) - {"reset_mask"})
    if unknown:
        raise ValueError(f"reset(): options {unknown} are not supported (navenv takes reset_mask only)")
    mask = options["reset_mask"]
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
        raise ValueError(f"reset(): options['reset_mask'] must be a bool numpy array of shape ({n},)")
    if not mask.any():
        raise ValueError("reset(): options['reset_mask'] selects no env")
    return mask


class VectorEnv(_Base):
    """num_envs navigation envs, stepped together (step) or by group (send/recv).

    Made by navenv.make_vec (in this process), navenv.connect (a navenv-server) or
    gymnasium.make_vec("navenv/Safety-v0", num_envs=N). autoreset_mode (metadata
    ["autoreset_mode"]) is fixed when it is made. With copy=False the arrays returned are views
    of the env's own buffers (or of the server's shared memory): valid until the next
    reset/step of the same rows (send of that group), never after close(). With copy=True (the
    default) they are fresh arrays."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}
    spec = None  # an EnvSpec when made by gymnasium.make_vec
    render_mode = None
    closed = False
    _np_random = None
    _np_random_seed = None

    def __init__(self, core, copy=True, where="", remake=None):
        # core: navenv._env.InProcess or Remote; where: how repr() names it; remake: (function,
        # kwargs) that make an equal env again (pickling).
        self._core = core
        self._copy = bool(copy)
        self._where = where
        self._remake = remake
        self.closed = False
        self.num_envs = core.num_envs
        self.navenv_spec = json.loads(core.spec_json)
        self._mode = parse_autoreset_mode(self.navenv_spec["autoreset"])
        self.metadata = {"render_modes": [], "autoreset_mode": self._mode}
        self.obs_dim, self.action_dim = core.obs_dim, core.action_dim
        self.single_observation_space, self.single_action_space = spaces_of(self.navenv_spec)
        self.observation_space = Box(np.tile(self.single_observation_space.low, (self.num_envs, 1)),
                                     np.tile(self.single_observation_space.high, (self.num_envs, 1)),
                                     (self.num_envs, self.obs_dim), np.float32)
        self.action_space = Box(np.tile(self.single_action_space.low, (self.num_envs, 1)),
                                np.tile(self.single_action_space.high, (self.num_envs, 1)),
                                (self.num_envs, self.action_dim), np.float32)
        self.groups = tuple(tuple(g) for g in core.groups)
        self.num_groups = len(self.groups)
        # Masks of info keys present in every env: one read-only array for all of them.
        self._true = {}
        self._group_views = [_Views(core.fields(g)) for g in range(self.num_groups)]
        self._group_results = [self._step_result(v, self._copy) for v in self._group_views]
        # One view of all envs where their rows are contiguous (in this process; one group).
        self._all = _Views(core.fields(-1)) if core.contiguous else None
        self._all_result = self._step_result(self._all, self._copy) if self._all is not None else None

    # ---- Gymnasium's VectorEnv ---------------------------------------------------------------
    @property
    def unwrapped(self):
        return self

    @property
    def copy(self):
        """True if results are fresh arrays, False if they are views (see the class doc)."""
        return self._copy

    @property
    def autoreset_mode(self):
        return self._mode

    @property
    def np_random(self):
        """A numpy Generator for the caller's own draws (Gymnasium's; the envs' task draws use
        navenv's streams, not it). Seeded by reset(seed=int)."""
        if self._np_random is None:
            self._np_random, self._np_random_seed = _np_random(None)
        return self._np_random

    @np_random.setter
    def np_random(self, value):
        self._np_random, self._np_random_seed = value, -1

    @property
    def np_random_seed(self):
        if self._np_random_seed is None:
            self._np_random, self._np_random_seed = _np_random(None)
        return self._np_random_seed

    @_one_call("reset()")
    def reset(self, *, seed=None, options=None):
        """New episodes: (obs, infos). seed: None (each env goes on with its task stream), an
        int S (env i is seeded with S + i) or a list of num_envs ints or Nones; an env seeded
        with s runs what navenv.Env reset with seed s runs (Gymnasium's semantics).
        options={"reset_mask": mask} resets only the envs where the bool array mask is True
        (the others' obs rows are returned as they are)."""
        seeds = _seed_list(seed, self.num_envs)
        mask = _reset_mask(options, self.num_envs)
        if mask is None and seeds is None:
            self._core.reset(None)
        else:
            ops = np.ones(self.num_envs, np.uint8) if mask is None else mask.astype(np.uint8)
            vals = np.zeros(self.num_envs, np.uint64)
            if seeds is not None:
                vals, seeded = seeds
                ops[seeded & (ops == 1)] = 2
            self._core.reset_some(ops, vals)
        if isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            self._np_random, self._np_random_seed = _np_random(int(seed))
        v, copy = self._all_views()
        obs = _env.copies((v.f["obs"],), v.rows)[0] if copy else v.f["obs"]
        if mask is None:
            now = _env.copies(v.now, v.rows) if copy else v.now
            infos = dict(zip(RESET_FIELDS, now))
            infos.update(self._all_true(RESET_FIELDS, v.rows))
        else:
            now = _env.masked_copies(v.now, mask) if copy else v.now
            infos = dict(zip(RESET_FIELDS, now))
            m = _read_only(mask.copy())
            infos.update(("_" + n, m) for n in RESET_FIELDS)
        return obs, infos

    def step(self, actions):
        """Steps every env with actions (num_envs, action_dim), physical units, clipped to the
        action bounds: (obs, rewards, terminations, truncations, infos). Where an episode ended,
        autoreset_mode says what obs holds and when the next episode starts."""
        a = self._actions(actions, "step()")
        if self._all_result is not None:
            # The step and its results in one C++ call, under the env's claim (Core.enter).
            return self._core.step_result(a, self._all_result)
        return self._step_groups(a)

    @_one_call("step()")
    def _step_groups(self, a):
        # A server of several groups: their rows concatenated, and copied like copy=True's.
        self._core.step(a)
        return self._step_result(_Views.concatenate(self._group_views), True).build()

    def render(self):
        """navenv renders no frames (render_mode None); navenv-render draws tasks and
        trajectories as SVG."""
        return None

    @_one_call("close()")
    def close(self, **kwargs):
        """Ends the envs (over a server: the session, so the server takes its next client).
        Idempotent; views handed out before must not be used after it. kwargs are accepted and
        ignored, as Gymnasium's close(**kwargs). Refused (RuntimeError) while another thread is
        inside a call of this env."""
        if not self.closed:
            self._core.close()
            self.closed = True

    def close_extras(self, **kwargs):
        self.close()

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
        name = f"{self.spec.id}, " if self.spec is not None else ""
        return (f"navenv.VectorEnv({name}{self.num_envs} envs, {self.num_groups} groups, {self._where}, "
                f"{_MODE_NAMES[self._mode]}, copy={self._copy}{', closed' if self.closed else ''})")

    def __reduce__(self):
        # A pickled env is made again from its arguments: the same envs, not the same state.
        if self._remake is None:
            raise TypeError("this navenv.VectorEnv cannot be pickled (it was not made by make_vec or connect)")
        fn, kwargs = self._remake
        return (_remake, (fn, kwargs))

    # ---- the group pair ----------------------------------------------------------------------
    @_one_call("send()")
    def send(self, group, actions):
        """Submits one group's actions (count, action_dim); the group is then in flight until
        recv() returns it. Over a server the step runs there meanwhile; in this process it
        runs here, at once (GIL released)."""
        self._group(group)
        self._core.send(group, self._actions(actions, f"send(group {group})"))

    @_one_call("recv()")
    def recv(self):
        """The next finished group: (group, obs, rewards, terminations, truncations, infos), the
        arrays of that group's rows (envs groups[group][0] ... + count). Groups come back in the
        order they were sent."""
        g = self._core.recv()
        return (g,) + self._group_results[g].build()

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
        """(views of all envs, whether to copy them): a server's groups are concatenated, and
        then copied like copy=True's (the concatenation's arrays are shared by the step's tuple
        and its final_info, whose rows are zeroed apart)."""
        if self._all is not None:
            return self._all, self._copy
        return _Views.concatenate(self._group_views), True

    def _all_true(self, names, rows):
        """{"_name": an all-True read-only mask} for names (one array shared by all)."""
        key = (names, rows)
        if key not in self._true:
            t = _read_only(np.ones(rows, np.bool_))
            self._true[key] = {"_" + n: t for n in names}
        return self._true[key]

    @staticmethod
    def _actions(actions, what):
        if type(actions) is np.ndarray and actions.dtype is _FLOAT32:
            return actions  # the common case, in one test (numpy's dtype != costs 0.1 us)
        a = actions if type(actions) is np.ndarray else np.asarray(actions)
        if a.dtype != np.float32:
            if not np.can_cast(a.dtype, np.float32, "same_kind"):
                raise ValueError(f"{what}: actions of dtype {a.dtype} cannot be cast safely to float32")
            with np.errstate(over="ignore"):  # beyond float32: inf, refused naming the env
                a = a.astype(np.float32)
        return a

    def _step_result(self, v, copy):
        """The maker of a step's results over the views v (_env.StepResult, in C++): the tuple
        with Gymnasium's infos, every key with its `_key` mask; where an env lacks a key its
        mask is False and, copied, its rows are 0 (stale views otherwise). Where every env has
        the keys, their masks are the shared read-only arrays of _all_true."""
        def true(names):
            return self._all_true(names, v.rows)["_" + names[0]]
        return _env.StepResult(v.per_step, v.final, v.end, v.flag_arrays, INFO_FIELDS, END_FIELDS, _STEP_ONLY_AT,
                               _RESET_AT, _MODE_CODES[self._mode], copy, true(INFO_FIELDS), true(RESET_FIELDS))


def spaces_of(spec):
    """(observation space, action space) of one env from a navenv spec (its obs_low/obs_high,
    null for an infinite bound, and action_low/action_high)."""
    def bound(values, inf):
        return np.array([inf if x is None else x for x in values], np.float32)
    d = spec["obs_dim"]
    obs = Box(bound(spec["obs_low"], -np.inf), bound(spec["obs_high"], np.inf), (d,), np.float32)
    act = Box(np.float32(spec["action_low"]), np.float32(spec["action_high"]), (spec["action_dim"],), np.float32)
    return obs, act


def _np_random(seed):
    if _seeding is not None:
        return _seeding.np_random(seed)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy) % 2**63
    return np.random.default_rng(seed), seed


def _remake(fn, kwargs):
    return fn(**kwargs)


def _config_args(config):
    """(JSON text, path) for an env config given as a dict, a path or None."""
    if config is None:
        return "", ""
    if isinstance(config, dict):
        return json.dumps(config), ""
    if isinstance(config, (str, os.PathLike)):
        return "", nonempty_path(config, "config")
    raise ValueError(f"config must be a dict, a path to a JSON file or None (got {type(config).__name__})")


def _seed_arg(seed):
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= seed <= _MAX_SEED:
        raise ValueError(f"seed must be an integer in [0, 2**64) (got {seed!r})")
    return int(seed)


def _int_arg(name, val, lo, hi, why=""):
    """val as an int in [lo, hi]; ValueError naming `name` otherwise (never the TypeError of a
    C++ int that it would overflow)."""
    if isinstance(val, bool) or not isinstance(val, (int, np.integer)):
        raise ValueError(f"{name} must be an integer (got {val!r})")
    if not lo <= int(val) <= hi:
        raise ValueError(f"{name} must be >= {lo} and <= {hi}{why} (got {int(val)})")
    return int(val)


def _num_envs_arg(num_envs):
    return _int_arg("num_envs", num_envs, 1, MAX_ENVS, " (navenv.MAX_ENVS, the most envs of one VecEnv)")


def in_process_core(dataset, num_envs, split="train", order="random", seed=0, config=None,
                    autoreset_mode=AutoresetMode.NEXT_STEP, groups=1):
    """navenv._env.InProcess over the dataset (a path or a shipped dataset's name)."""
    config_json, config_path = _config_args(config)
    return _env.InProcess(dataset_path(dataset), _num_envs_arg(num_envs), _int_arg("groups", groups, 1, MAX_ENVS),
                          str(split), str(order), _seed_arg(seed),
                          _MODE_NAMES[parse_autoreset_mode(autoreset_mode)], config_json, config_path)


def make_vec(dataset, num_envs, split="train", order="random", seed=0, config=None, copy=True, groups=1,
             autoreset_mode=AutoresetMode.NEXT_STEP):
    """num_envs envs of `dataset` (a dataset JSON file, or a shipped dataset's name: "safety",
    "safety700", "polamp12") in this process.

    split: "train" or "val"; order: "random" (env i draws tasks from stream (seed, i), as
    navenv-train and navenv-server --seed do) or "ordered" (env i runs tasks i, i + N, ...);
    config: the env config as a dict or a JSON file (the "env" key of navenv-train's config,
    navenv-server's --config); copy: see VectorEnv; groups: how send/recv split the envs (as
    navenv-server --groups does); autoreset_mode: NEXT_STEP (Gymnasium's default), SAME_STEP
    (navenv-train's) or DISABLED. Bad arguments and bad files raise ValueError with the
    loader's message."""
    kwargs = dict(dataset=os.fspath(dataset), num_envs=num_envs, split=split, order=order, seed=seed,
                  config=config, copy=copy, groups=groups, autoreset_mode=parse_autoreset_mode(autoreset_mode))
    core = in_process_core(dataset, num_envs, split, order, seed, config, autoreset_mode, groups)
    return VectorEnv(core, copy, "in-process", remake=(make_vec, kwargs))


def _timeout_arg(name, timeout):
    """timeout as float seconds in (0, 1e6]; ValueError naming the argument otherwise (NaN, inf,
    <= 0, not a number)."""
    if isinstance(timeout, bool) or not isinstance(timeout, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a number of seconds in (0, 1e6], got {timeout!r}")
    return _env.check_timeout(name, float(timeout))


def connect(name, timeout=5.0, copy=True):
    """The envs of the running navenv-server `name` (its segment /dev/shm/navenv-NAME), one
    client at a time, in the server's autoreset mode (navenv-server --autoreset). Waits up to
    `timeout` seconds (in (0, 1e6]) for it to appear, or for a slot that a dead or departing
    client held to be freed, and as long for any one answer later: a server that died, shut
    down or stopped answering raises navenv.ServerError naming it, and so does a server with a
    live client attached, at once. Ctrl-C ends any of these waits (KeyboardInterrupt)."""
    kwargs = dict(name=name, timeout=timeout, copy=copy)
    core = _env.Remote(str(name), _timeout_arg("timeout", timeout))
    return VectorEnv(core, copy, f"server '{name}'", remake=(connect, kwargs))


def _make_vec_entry(num_envs, dataset="safety700", split="train", config=None, seed=0, order="random",
                    autoreset_mode=AutoresetMode.NEXT_STEP, copy=True, groups=1, **unknown):
    """gymnasium.make_vec's vector_entry_point of the registered ids."""
    if unknown:
        raise ValueError(f"navenv: unknown arguments {sorted(unknown)} (dataset, split, config, seed, order, "
                         "autoreset_mode, copy, groups)")
    return make_vec(dataset, num_envs, split=split, order=order, seed=seed, config=config, copy=copy,
                    groups=groups, autoreset_mode=autoreset_mode)
