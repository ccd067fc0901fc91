"""navenv.wrappers: Gymnasium vector wrappers that do in one call what Gymnasium's own do env by
env. Gymnasium's vector ClipAction (1.0-1.3) applies the single-env wrapper's np.clip to each
sub-env's action in a Python loop, 3.4 us per env on this machine, over twice a navenv step:
ClipAction here clips the whole batch at once (0.3 us for 64 envs, docs/performance.md), with the
same spaces and results (tests/python/test_gymnasium.py compares the two). Needs Gymnasium."""
import gymnasium
import numpy as np

from . import _env


class ClipAction(gymnasium.vector.VectorActionWrapper):
    """gymnasium.wrappers.vector.ClipAction in one call: actions are clipped to the wrapped
    env's action space, and the wrapper's action space is unbounded, as Gymnasium's is."""

    def __init__(self, env):
        super().__init__(env)
        self._low, self._high = env.action_space.low, env.action_space.high
        # The clip in one C++ call for a float32 batch of the box's shape (None otherwise).
        float32 = self._low.dtype == np.float32 and self._high.dtype == np.float32
        self._clip = _env.Clip(self._low, self._high) if float32 else None
        self.single_action_space = gymnasium.spaces.Box(-np.inf, np.inf, env.single_action_space.shape,
                                                        env.single_action_space.dtype)
        self.action_space = gymnasium.spaces.Box(-np.inf, np.inf, env.action_space.shape, env.action_space.dtype)

    def actions(self, actions):
        # np.clip's result (NaN kept), without numpy 1.24's per-call checks of np.clip: in one
        # C++ pass for a float32 C-contiguous ndarray of the box's shape (the common case), by
        # numpy for anything else (other dtypes, broadcasting, lists, subclasses).
        out = self._clip(actions) if self._clip is not None else None
        return np.minimum(np.maximum(actions, self._low), self._high) if out is None else out
