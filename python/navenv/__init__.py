"""navenv: vectorized car-navigation envs (the POLAMP task), in this process or over a navenv-server."""
from . import _env

protocol_version = _env.protocol_version
