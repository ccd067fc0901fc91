"""navenv.Env: one navigation env as a gymnasium.Env (when Gymnasium can be imported), in this
process: what gymnasium.make("navenv/Safety-v0") gives. It is a one-env navenv VecEnv with
autoreset disabled, so its bytes are those of env 0 of a navenv.VectorEnv; Gymnasium's
SyncVectorEnv over N of them gives what the native vector env gives (tested)."""
import json
import os

import numpy as np

from .spaces import HAVE_GYMNASIUM
from .vector import (END_FIELDS, INFO_FIELDS, _NOW, RESET_FIELDS, AutoresetMode, _one_call, _Views, _remake,
                     in_process_core, spaces_of)
from .vector import _np_random as _new_rng

if HAVE_GYMNASIUM:
    import gymnasium
    _Base = gymnasium.Env
else:
    _Base = object


def _scalar(a):
    """Row 0 of a step-field array as the numpy scalar of its dtype, or a Python bool for a
    flag (Gymnasium's vector envs batch np.number scalars and bools into arrays of their dtype,
    and anything else, np.bool_ included, into object arrays)."""
    return a[0].copy() if a.dtype != np.bool_ else bool(a[0])


class Env(_Base):
    """One env of `dataset` (a path or a shipped dataset's name), Gymnasium's single-env API:
    reset(seed=None, options=None) -> (obs, info), step(action) -> (obs, reward, terminated,
    truncated, info). Observations are float32 within observation_space (bounded where the
    data are), actions (a, omega) in physical units, clipped by the env. info holds the cost
    and the other step fields (navenv.INFO_FIELDS), and where an episode ended
    navenv.END_FIELDS. seed (construction): the task stream (seed, 0); reset(seed=s) restarts
    it as stream (s, 0)."""

    metadata = {"render_modes": [], "render_fps": 10}
    render_mode = None

    def __init__(self, dataset="safety700", split="train", config=None, seed=0, order="random",
                 render_mode=None):
        if render_mode is not None:
            raise ValueError(f"navenv.Env: render_mode {render_mode!r} is not supported (navenv renders no "
                             "frames; navenv-render draws tasks and trajectories as SVG)")
        self._kwargs = dict(dataset=os.fspath(dataset), split=split, config=config, seed=seed, order=order)
        self._core = in_process_core(dataset, 1, split, order, seed, config, AutoresetMode.DISABLED)
        self.navenv_spec = json.loads(self._core.spec_json)
        self.observation_space, self.action_space = spaces_of(self.navenv_spec)
        self._v = _Views(self._core.fields(-1))
        self._ops = np.full(1, 2, np.uint8)
        self._seeds = np.zeros(1, np.uint64)
        self._action = np.zeros((1, 2), np.float32)
        self._closed = False

    @_one_call("reset()")
    def reset(self, *, seed=None, options=None):
        if HAVE_GYMNASIUM:
            super().reset(seed=seed)
        elif seed is not None:
            self._np_random, self._np_random_seed = _new_rng(seed)
        if options:
            raise ValueError(f"navenv.Env.reset(): options {sorted(options)} are not supported")
        if seed is None:
            self._core.reset(None)
        else:
            if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
                raise ValueError(f"navenv.Env.reset(): seed must be an integer in [0, 2**64) (got {seed!r})")
            self._seeds[0] = int(seed)
            self._core.reset_some(self._ops, self._seeds)
        f = self._v.f
        return f["obs"][0].copy(), {n: _scalar(f[_NOW[n]]) for n in RESET_FIELDS}

    @_one_call("step()")
    def step(self, action):
        a = np.asarray(action)
        if a.shape != (2,):
            raise ValueError(f"navenv.Env.step(): action of shape {a.shape}, expected (2,)")
        if not np.can_cast(a.dtype, np.float32, "same_kind"):
            raise ValueError(f"navenv.Env.step(): action of dtype {a.dtype} cannot be cast safely to float32")
        with np.errstate(over="ignore"):
            self._action[0] = a
        self._core.step(self._action)
        f = self._v.f
        term, trunc = bool(f["terminated"][0]), bool(f["truncated"][0])
        info = {n: _scalar(f[_NOW.get(n, n)]) for n in INFO_FIELDS}
        if term or trunc:
            info.update((n, _scalar(f[n])) for n in END_FIELDS)
        return f["obs"][0].copy(), float(f["reward"][0]), term, trunc, info

    def render(self):
        return None

    @_one_call("close()")
    def close(self):
        if not self._closed:
            self._core.close()
            self._closed = True

    def __reduce__(self):
        # A pickled env is made again from its arguments: the same env, not the same state.
        return (_remake, (Env, self._kwargs))

    def __repr__(self):
        return f"navenv.Env({self._kwargs['dataset']}, split={self._kwargs['split']})"

    if not HAVE_GYMNASIUM:
        _np_random = None
        _np_random_seed = None

        @property
        def np_random(self):
            if self._np_random is None:
                self._np_random, self._np_random_seed = _new_rng(None)
            return self._np_random

        @property
        def unwrapped(self):
            return self

