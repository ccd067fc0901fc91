"""navenv: vectorized car-navigation envs (the POLAMP task), in this process or over a navenv-server.

    import navenv
    envs = navenv.make_vec("datasets/safety.json", num_envs=64, seed=1)   # or navenv.connect(name)

The API follows Gymnasium's VectorEnv (1.x, same-step autoreset); docs/python.md describes it."""
from . import _env
from .server import SpawnedServer, server_binary, spawn_server
from .spaces import HAVE_GYMNASIUM, Box
from .vector import INFO_FIELDS, STEP_FIELDS, ServerError, VectorEnv, connect, make_vec

protocol_version = _env.protocol_version

__all__ = ["Box", "HAVE_GYMNASIUM", "INFO_FIELDS", "STEP_FIELDS", "ServerError", "SpawnedServer",
           "VectorEnv", "connect", "make_vec", "protocol_version", "server_binary", "spawn_server"]
