"""navenv: vectorized car-navigation envs (the POLAMP task), in this process or over a navenv-server.

    import navenv
    envs = navenv.make_vec("safety700", num_envs=64, seed=1)   # or navenv.connect(name)
    env = navenv.Env("safety700")                              # one env

With Gymnasium >= 1.0 importable, VectorEnv is a gymnasium.vector.VectorEnv, Env a gymnasium.Env,
and the ids navenv/Safety-v0 and navenv/POLAMP12-v0 are registered (gymnasium.make,
gymnasium.make_vec). docs/python.md describes the API."""
from . import _env
from .datasets import dataset_path, shipped_datasets
from .env import Env
from .evaluate import evaluate
from .server import SpawnedServer, server_binary, spawn_server
from .spaces import HAVE_GYMNASIUM, Box
from .vector import (END_FIELDS, INFO_FIELDS, MAX_ENVS, RESET_FIELDS, STEP_FIELDS, AutoresetMode, ServerError,
                     VectorEnv, connect, make_vec, parse_autoreset_mode)

protocol_version = _env.protocol_version

if HAVE_GYMNASIUM:
    from .registration import register_envs as _register_envs
    _register_envs()

__all__ = ["AutoresetMode", "Box", "END_FIELDS", "Env", "HAVE_GYMNASIUM", "INFO_FIELDS", "MAX_ENVS", "RESET_FIELDS",
           "STEP_FIELDS", "ServerError", "SpawnedServer", "VectorEnv", "connect", "dataset_path", "evaluate",
           "make_vec", "parse_autoreset_mode", "protocol_version", "server_binary", "shipped_datasets",
           "spawn_server"]
