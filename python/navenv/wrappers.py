"""navenv.wrappers: Gymnasium vector wrappers that do in one numpy call what Gymnasium's own do
env by env. Gymnasium's vector ClipAction (1.0-1.3) applies the single-env wrapper's np.clip to
each sub-env's action in a Python loop, 3.4 us per env on this machine, over twice a
navenv step: ClipAction here clips the whole batch at once, with the same spaces and results
(tests/python/test_gymnasium.py compares the two). Needs Gymnasium."""
import gymnasium
import numpy as np


class ClipAction(gymnasium.vector.VectorActionWrapper):
    """gymnasium.wrappers.vector.ClipAction in one call: actions are clipped to the wrapped
    env's action space, and the wrapper's action space is unbounded, as Gymnasium's is."""

    def __init__(self, env):
        super().__init__(env)
        self._low, self._high = env.action_space.low, env.action_space.high
        self.single_action_space = gymnasium.spaces.Box(-np.inf, np.inf, env.single_action_space.shape,
                                                        env.single_action_space.dtype)
        self.action_space = gymnasium.spaces.Box(-np.inf, np.inf, env.action_space.shape, env.action_space.dtype)

    def actions(self, actions):
        # np.clip's result (NaN kept), without numpy 1.24's per-call checks of np.clip.
        return np.minimum(np.maximum(actions, self._low), self._high)
