"""The Box space: gymnasium.spaces.Box when Gymnasium (>= 1.0) can be imported, otherwise an equivalent
with the same attributes and methods the package and learners use (shape, dtype, low, high,
sample, contains, seed)."""
import numpy as np

try:
    import gymnasium
    # The 1.x vector API (VectorEnv, infos with _key masks) is what navenv follows.
    HAVE_GYMNASIUM = int(gymnasium.__version__.split(".")[0]) >= 1
except ImportError:
    HAVE_GYMNASIUM = False

if HAVE_GYMNASIUM:
    from gymnasium.spaces import Box  # noqa: F401
else:

    class Box:
        """A box in R^n: values of `dtype` in [low, high] elementwise (bounds may be infinite)."""

        def __init__(self, low, high, shape=None, dtype=np.float32, seed=None):
            self.dtype = np.dtype(dtype)
            if shape is None:
                shape = np.shape(low) if np.ndim(low) else np.shape(high)
            self.shape = tuple(int(s) for s in shape)
            self.low = np.broadcast_to(np.asarray(low, self.dtype), self.shape).copy()
            self.high = np.broadcast_to(np.asarray(high, self.dtype), self.shape).copy()
            if np.any(self.low > self.high):
                raise ValueError("Box: low > high somewhere")
            self.np_random = np.random.default_rng(seed)

        def seed(self, seed=None):
            self.np_random = np.random.default_rng(seed)
            return [seed]

        def is_bounded(self, manner="both"):
            below, above = np.all(np.isfinite(self.low)), np.all(np.isfinite(self.high))
            return {"both": below and above, "below": below, "above": above}[manner]

        def sample(self):
            """Uniform in bounded dimensions, normal / exponential where a bound is infinite
            (as Gymnasium's Box samples)."""
            lo, hi = self.low.astype(np.float64), self.high.astype(np.float64)
            fl, fh = np.isfinite(lo), np.isfinite(hi)
            out = np.empty(self.shape)
            both, none = fl & fh, ~fl & ~fh
            only_lo, only_hi = fl & ~fh, ~fl & fh
            out[both] = self.np_random.uniform(lo[both], hi[both])
            out[none] = self.np_random.normal(size=int(none.sum()))
            out[only_lo] = lo[only_lo] + self.np_random.exponential(size=int(only_lo.sum()))
            out[only_hi] = hi[only_hi] - self.np_random.exponential(size=int(only_hi.sum()))
            return out.astype(self.dtype)

        def contains(self, x):
            x = np.asarray(x)
            return bool(x.shape == self.shape and np.can_cast(x.dtype, self.dtype, "same_kind")
                        and np.all(x >= self.low) and np.all(x <= self.high))

        __contains__ = contains

        def __eq__(self, other):
            return (isinstance(other, Box) and self.shape == other.shape and self.dtype == other.dtype
                    and np.array_equal(self.low, other.low) and np.array_equal(self.high, other.high))

        def __repr__(self):
            return f"Box({self.low.min()}, {self.high.max()}, {self.shape}, {self.dtype})"
