"""navenv.spawn_server: a navenv-server child of this process, stopped (and its segment gone)
when the with-block ends, and killed with this process (util::ChildProcess, PR_SET_PDEATHSIG)."""
import contextlib
import itertools
import os
import tempfile
import time

from . import _env
from .datasets import dataset_path, nonempty_path
from .vector import (_MODE_NAMES, MAX_ENVS, AutoresetMode, ServerError, _config_args, _int_arg, _num_envs_arg,
                     _seed_arg, _timeout_arg, connect, parse_autoreset_mode)

_names = itertools.count()


def server_binary(path=None):
    """The navenv-server to start: `path`, else $NAVENV_SERVER, else the one installed with the
    package (<package>/bin/navenv-server, pip install), else the one of this build
    (<build>/python/navenv -> <build>/bin/navenv-server)."""
    here = os.path.dirname(os.path.abspath(__file__))
    candidates = [nonempty_path(path, "server")] if path is not None else [os.environ["NAVENV_SERVER"]] if os.environ.get("NAVENV_SERVER") else [
        os.path.join(here, "bin", "navenv-server"), os.path.join(here, os.pardir, os.pardir, "bin", "navenv-server")]
    for c in candidates:
        if os.path.isfile(c) and os.access(c, os.X_OK):
            return os.path.normpath(c)
    raise FileNotFoundError(f"navenv-server not found at {' or '.join(os.path.normpath(c) for c in candidates)} "
                            "(build it, or pass server= or set NAVENV_SERVER)")


class SpawnedServer:
    """A running navenv-server: .name, .pid, .log_path, .connect(), .stop()."""

    def __init__(self, child, name, log_path):
        self._child, self.name, self.pid, self.log_path = child, name, child.pid, log_path

    def connect(self, timeout=5.0, copy=True):
        """navenv.connect(self.name, timeout, copy)."""
        return connect(self.name, timeout=timeout, copy=copy)

    def running(self):
        return self._child.running()

    def stop(self, timeout=5.0):
        """SIGTERM (SIGKILL after `timeout` s), then removes the segment if the server could
        not; returns how it ended ("exited with status 0"). Idempotent. Ctrl-C meanwhile kills
        it at once (and still removes the segment). Only the process that spawned the server may
        stop it: in a forked child this raises RuntimeError and leaves the server alone."""
        try:
            text = self._child.stop(_timeout_arg("timeout", timeout))
        finally:
            if self._child.owned:
                _env.remove_segment_if_server(self.name, self.pid)
        return text

    def log_tail(self, lines=5):
        try:
            with open(self.log_path, errors="replace") as f:
                return " | ".join(f.read().strip().splitlines()[-lines:])
        except OSError:
            return ""

    def __repr__(self):
        return f"navenv.SpawnedServer(name={self.name!r}, pid={self.pid})"


@contextlib.contextmanager
def spawn_server(dataset, num_envs, groups=1, seed=0, split="train", order="random", config=None,
                 threads=None, name=None, server=None, cpu=None, timeout=10.0, log=None,
                 autoreset_mode=AutoresetMode.NEXT_STEP):
    """Starts navenv-server on `dataset` with num_envs envs in `groups` groups, waits until it
    serves, and yields a SpawnedServer; on exit stops it and leaves no segment behind.

    The arguments are navenv-server's flags (dataset a file or a shipped dataset's name, config
    a dict or a JSON file, threads/cpu as --threads/--cpu, autoreset_mode as --autoreset; the
    default is Gymnasium's NEXT_STEP, navenv-server's own default is same-step). name: the server name (default: a fresh one). server: the binary (see
    server_binary). log: where its stderr goes (default: a temporary file, removed after a clean
    stop). A server that exits or is not serving within `timeout` s raises ServerError with the
    end of its log. Spawn from a thread that outlives the server (the main thread): the server
    gets SIGTERM when that thread ends."""
    binary = server_binary(server)
    name = name or f"py{os.getpid()}-{next(_names)}"
    _env.shm_path(name)  # validates the name (ValueError)
    timeout = _timeout_arg("timeout", timeout)
    flags = dict(split=split, order=order, autoreset=_MODE_NAMES[parse_autoreset_mode(autoreset_mode)],
                 num_envs=_num_envs_arg(num_envs), groups=_int_arg("groups", groups, 1, MAX_ENVS), seed=_seed_arg(seed),
                 threads=None if threads is None else _int_arg("threads", threads, 1, 2**31 - 1),
                 cpu=None if cpu is None else _int_arg("cpu", cpu, -1, 2**31 - 1))
    config_json, config_path = _config_args(config)
    tmp = []
    if config_json:
        fd, config_path = tempfile.mkstemp(prefix=f"navenv-{name}-", suffix=".json")
        with os.fdopen(fd, "w") as f:
            f.write(config_json)
        tmp.append(config_path)
    args = _env.server_args(name, dataset_path(dataset), config=config_path or None, **flags)
    own_log = log is None
    log_path = os.path.join(tempfile.gettempdir(), f"navenv-server-{name}.log") if own_log else nonempty_path(log, "log")
    s = None
    clean = False
    try:
        s = SpawnedServer(_env.Child(binary, args, log_path), name, log_path)
        deadline = time.monotonic() + timeout
        while not _env.server_ready(name, s.pid):
            ended = s._child.poll()
            if ended is not None:
                raise ServerError(f"navenv server '{name}' (pid {s.pid}) {ended} before serving: {s.log_tail()}")
            if time.monotonic() > deadline:
                raise ServerError(f"navenv server '{name}' (pid {s.pid}) not serving after {timeout} s: "
                                  f"{s.log_tail()}")
            time.sleep(0.005)
        yield s
        clean = True
    finally:
        # A forked child leaving the block leaves the parent's server, config and log alone.
        if s is None or s._child.owned:
            try:
                if s is not None:
                    ended = s.stop()
                    clean = clean and ended == "exited with status 0"
            finally:
                for p in tmp:
                    os.unlink(p)
            if own_log and clean:
                with contextlib.suppress(OSError):
                    os.unlink(log_path)
