"""Observation and action spaces, shaped like Gymnasium's (Box, Discrete, Dict).

They describe what mvrl's C++ envs accept and return; `sample()` draws from
a numpy Generator seeded with `seed()`, `contains()` checks a value.
"""
import numpy as np


class Space:
    def __init__(self, shape, dtype):
        self.shape = tuple(shape) if shape is not None else None
        self.dtype = np.dtype(dtype) if dtype is not None else None
        self._rng = np.random.default_rng()

    def seed(self, seed=None):
        self._rng = np.random.default_rng(seed)
        return [seed]


class Box(Space):
    """A float32 array of `shape` with per-element bounds `low` and `high`."""

    def __init__(self, low, high, shape=None, dtype=np.float32):
        if shape is None:
            shape = np.shape(low)
        super().__init__(shape, dtype)
        self.low = np.broadcast_to(np.asarray(low, dtype=self.dtype), self.shape).copy()
        self.high = np.broadcast_to(np.asarray(high, dtype=self.dtype), self.shape).copy()

    def sample(self):
        # Unbounded elements draw from N(0, 1), half-bounded ones from the bound plus an exponential.
        low, high = self.low.astype(np.float64), self.high.astype(np.float64)
        out = self._rng.standard_normal(self.shape)
        lo_ok, hi_ok = np.isfinite(low), np.isfinite(high)
        both = lo_ok & hi_ok
        out[both] = self._rng.uniform(low[both], high[both])
        only_lo = lo_ok & ~hi_ok
        out[only_lo] = low[only_lo] + self._rng.exponential(size=int(only_lo.sum()))
        only_hi = hi_ok & ~lo_ok
        out[only_hi] = high[only_hi] - self._rng.exponential(size=int(only_hi.sum()))
        return out.astype(self.dtype)

    def contains(self, x):
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def __repr__(self):
        lo = self.low.min() if self.low.size else 0.0
        hi = self.high.max() if self.high.size else 0.0
        return f"Box({lo}, {hi}, {self.shape}, {self.dtype})"

    def __eq__(self, other):
        return (isinstance(other, Box) and self.shape == other.shape and np.array_equal(self.low, other.low)
                and np.array_equal(self.high, other.high))


class Discrete(Space):
    """The integers 0 .. n-1."""

    def __init__(self, n):
        super().__init__((), np.int64)
        self.n = int(n)

    def sample(self):
        return int(self._rng.integers(self.n))

    def contains(self, x):
        try:
            v = np.asarray(x)
        except Exception:
            return False
        return v.shape == () and float(v) == int(v) and 0 <= int(v) < self.n

    def __repr__(self):
        return f"Discrete({self.n})"

    def __eq__(self, other):
        return isinstance(other, Discrete) and self.n == other.n


class Dict(Space):
    """One space per key, in order (mvrl: one per view, by view name)."""

    def __init__(self, spaces):
        super().__init__(None, None)
        self.spaces = dict(spaces)

    def __getitem__(self, key):
        return self.spaces[key]

    def __iter__(self):
        return iter(self.spaces)

    def keys(self):
        return self.spaces.keys()

    def items(self):
        return self.spaces.items()

    def seed(self, seed=None):
        for i, s in enumerate(self.spaces.values()):
            s.seed(None if seed is None else seed + i)
        return [seed]

    def sample(self):
        return {k: s.sample() for k, s in self.spaces.items()}

    def contains(self, x):
        return isinstance(x, dict) and x.keys() == self.spaces.keys() and all(
            s.contains(x[k]) for k, s in self.spaces.items())

    def __repr__(self):
        return "Dict(" + ", ".join(f"{k!r}: {s!r}" for k, s in self.spaces.items()) + ")"

    def __eq__(self, other):
        return isinstance(other, Dict) and self.spaces == other.spaces


def from_dict(d):
    """A space from the C++ module's description (kind, shape, n, low, high)."""
    if d["kind"] == "discrete":
        return Discrete(d["n"])
    return Box(d["low"], d["high"], tuple(d["shape"]))


def batched(space, n):
    """The space of n stacked samples of `space` (as a vectorised env's)."""
    if isinstance(space, Dict):
        return Dict({k: batched(s, n) for k, s in space.items()})
    if isinstance(space, Discrete):
        return Box(0, space.n - 1, (n,), np.int64)
    return Box(np.broadcast_to(space.low, (n,) + space.shape), np.broadcast_to(space.high, (n,) + space.shape))
