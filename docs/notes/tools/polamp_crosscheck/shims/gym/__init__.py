"""Minimal stand-in for the `gym` package, so that the reference runs without gym: only what the
reference POLAMP env and its goal wrapper touch (gym.Env, gym.Wrapper, gym.spaces.Box / Dict)."""
from . import spaces

__all__ = ["Env", "Wrapper", "spaces"]


class Env:
    pass


class Wrapper(Env):
    def __init__(self, env):
        self.env = env
