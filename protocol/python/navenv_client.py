#!/usr/bin/python3
"""A navenv learner in Python, written from docs/protocol.md alone (no C++ headers): connects
to a running navenv-server, drives it with uniform random actions double-buffered over its
groups, and prints episode outcomes. The arrays are numpy views of the shared memory (no
copies); the few atomic operations go through libatomic (lock-free on x86-64, so they interoperate
with the server's std::atomic) and sleeping through the futex system call.

Usage: protocol/python/navenv_client.py --name NAME [--steps S] [--seed K]   (needs numpy)
"""
import argparse
import ctypes
import json
import mmap
import os
import struct
import sys
import time

import numpy as np

PROTOCOL_VERSION = 3
LAYOUT_HASH = 0xB1E1D450E586F2F3  # layout_hash() of protocol v3 (the spec's "layout_hash")
MAGIC = 0x4D53564E4556414E
RELAXED, ACQUIRE, RELEASE, SEQ_CST = 0, 2, 3, 5
SYS_FUTEX, FUTEX_WAIT, FUTEX_WAKE = 202, 0, 1
RING_SLOTS, SLICE_S, SPIN_S = 128, 0.05, 0.0001
STEP, RESET, CLOSE, RESET_SEEDED, RESET_SOME = 1, 2, 3, 4, 5
REQUEST_BYTES = 24  # {u32 kind, i32 group, u64 seq, u64 seed}
TYPES = {"f32": np.float32, "i32": np.int32, "u8": np.uint8, "u64": np.uint64}

_libc = ctypes.CDLL(None, use_errno=True)
_atomic = ctypes.CDLL("libatomic.so.1")


def _fn(name, res, *args):
    f = getattr(_atomic, name)
    f.restype, f.argtypes = res, list(args)
    return f


_load4 = _fn("__atomic_load_4", ctypes.c_uint32, ctypes.c_void_p, ctypes.c_int)
_load8 = _fn("__atomic_load_8", ctypes.c_uint64, ctypes.c_void_p, ctypes.c_int)
_store4 = _fn("__atomic_store_4", None, ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int)
_store8 = _fn("__atomic_store_8", None, ctypes.c_void_p, ctypes.c_uint64, ctypes.c_int)
_add4 = _fn("__atomic_fetch_add_4", ctypes.c_uint32, ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int)
_cas4 = _fn("__atomic_compare_exchange_4", ctypes.c_bool, ctypes.c_void_p, ctypes.c_void_p,
            ctypes.c_uint32, ctypes.c_bool, ctypes.c_int, ctypes.c_int)


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


def _stat(pid):
    """(state, start time) from /proc/<pid>/stat, or None."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        return fields[0], int(fields[19])
    except (OSError, IndexError, ValueError):
        return None


def _alive(pid, start):
    s = _stat(pid)
    return pid > 0 and s is not None and s[0] not in "ZXx" and (start == 0 or s[1] == start)


class ServerError(RuntimeError):
    pass


class Client:
    """One session with a server. It is the connecting process's: a fork()ed child's copy
    refuses every request (RuntimeError) and its close() leaves the parent's session alone."""

    def __init__(self, name, timeout=5.0):
        self.name, self.pid = name, 0
        self.owner = os.getpid()
        path = f"/dev/shm/navenv-{name}"
        deadline = time.monotonic() + timeout
        while True:
            try:
                fd = os.open(path, os.O_RDWR)
                size = os.fstat(fd).st_size
                if size >= 40:
                    break
                os.close(fd)
            except FileNotFoundError:
                pass
            except PermissionError:
                raise ServerError(f"navenv server '{name}': cannot open {path}: permission denied "
                                  "(a segment is private to the user who started its server)")
            if time.monotonic() > deadline:
                raise ServerError(f"navenv server '{name}' not available after {timeout} s: no segment {path}")
            time.sleep(0.01)
        self.mm = mmap.mmap(fd, size)
        os.close(fd)
        self.base = ctypes.addressof(ctypes.c_char.from_buffer(self.mm))
        while _load4(self.base, ACQUIRE) == 0:  # state: being created
            if time.monotonic() > deadline:
                raise ServerError(f"navenv server '{name}': segment {path} never became ready")
            time.sleep(0.01)
        version, magic, layout, self.pid, _, self.start = struct.unpack_from("<IQQiIQ", self.mm, 4)
        if magic != MAGIC:
            raise ServerError(f"{path} is not a navenv segment")
        if version != PROTOCOL_VERSION or layout != LAYOUT_HASH:
            raise ServerError(f"{self.who()} speaks protocol {version} layout {layout:#018x}, this client "
                              f"protocol {PROTOCOL_VERSION} layout {LAYOUT_HASH:#018x}")
        me = os.getpid()
        self.attached = 0  # our pid once the slot is ours
        told = 0
        while True:  # docs/protocol.md, attach: a slot held by a dead client is waited for
            self.check()
            expected = ctypes.c_uint32(0)
            if _cas4(self.base + 128, ctypes.byref(expected), me, False, SEQ_CST, SEQ_CST):
                break
            holder = ctypes.c_int32(expected.value).value
            alive = _alive(holder, 0)
            # Only an announced holder (client_ready) is a session; an unannounced live one is
            # attaching, or is bytes that the server frees within a second: wait for it.
            if alive and _load4(self.base + 132, ACQUIRE) == 1:
                raise ServerError(f"{self.who()} already has a client attached (pid {holder}); one client at a time")
            what = f"pid {holder}, which never attached" if alive else f"dead client pid {holder}"
            if time.monotonic() > deadline:
                raise ServerError(f"{self.who()} not available after {timeout} s: still held by {what}")
            if told != holder and holder > 0:  # -1: the server is repairing the segment
                told = holder
                print(f"navenv_client.py: {self.who()}: the client slot is held by {what}; "
                      "waiting for the server to free it", file=sys.stderr)
            time.sleep(0.01)
        spec_offset, spec_bytes = struct.unpack_from("<QQ", self.mm, 64)
        if spec_offset + spec_bytes > size:
            raise ServerError(f"{self.who()}: segment {path} is corrupt: spec at {spec_offset}, "
                              f"{spec_bytes} bytes, beyond its {size} bytes")
        self.spec = json.loads(self.mm[spec_offset:spec_offset + spec_bytes])
        lay = self.spec["layout"]
        self.requests, self.completions = lay["requests_offset"], lay["completions_offset"]
        # The slot is ours and the server reads the rings only after client_ready: empty them,
        # in case a departed client wrote requests after its session ended.
        for ring in (self.requests, self.completions):
            for off in (0, 8, 64, 72):
                _store8(self.base + ring + off, 0, RELAXED)
        _store8(self.base + 136, _stat(me)[1], RELAXED)
        _store4(self.base + 132, 1, RELEASE)
        _add4(self.base + 192, 1, RELEASE)
        self._wake(self.base + 192)
        if _load4(self.base + 128, ACQUIRE) != me:  # freed by the server: we took over a second
            raise ServerError(f"{self.who()} released this client's slot while it attached; try again")
        self.attached = me
        dims = {"1": 1, "obs_dim": self.spec["obs_dim"], "action_dim": self.spec["action_dim"]}
        self.groups = []
        for g in lay["groups"]:
            views = {"first": g["first"], "count": g["count"]}
            for f in lay["fields"]:
                width = dims[f["per_env"]]
                a = np.frombuffer(self.mm, TYPES[f["type"]], g["count"] * width, g["offsets"][f["name"]])
                views[f["name"]] = a.reshape(g["count"], width) if width > 1 else a
            self.groups.append(views)
        self.seq, self.pending = 0, 0

    def who(self):
        return f"navenv server '{self.name}'" + (f" (pid {self.pid})" if self.pid else "")

    def check_owner(self):
        """Raises RuntimeError in a forked child: the session and the segment are the parent's."""
        if os.getpid() != self.owner:
            raise RuntimeError(f"this client of {self.who()} was made by pid {self.owner}; a forked child "
                               f"(pid {os.getpid()}) cannot use it: connect a new client in the child")

    def check(self):
        if _load4(self.base, ACQUIRE) == 2:
            raise ServerError(f"{self.who()} shut down")
        if not _alive(self.pid, self.start):
            raise ServerError(f"{self.who()} died")
        if self.attached and _load4(self.base + 128, ACQUIRE) != self.attached:
            raise ServerError(f"{self.who()} ended this client's session")

    def _wake(self, addr):
        _libc.syscall(SYS_FUTEX, ctypes.c_void_p(addr), FUTEX_WAKE, 0x7FFFFFFF, None, None, 0)

    def _push(self, kind, group, seed=0):
        self.check_owner()
        ring = self.base + self.requests
        w = _load8(ring, RELAXED)
        while w - _load8(ring + 64, ACQUIRE) >= RING_SLOTS:
            self.check()
            time.sleep(0.001)
        self.seq += 1
        struct.pack_into("<IiQQ", self.mm, self.requests + 128 + (w % RING_SLOTS) * REQUEST_BYTES,
                         kind, group, self.seq, seed)
        _store8(ring, w + 1, RELEASE)
        if _add4(self.base + 196, 0, SEQ_CST) != 0:  # server asleep: ring its bell
            _add4(self.base + 192, 1, RELEASE)
            self._wake(self.base + 192)

    def submit_step(self, g):
        self._push(STEP, g)
        self.pending += 1

    def submit_reset(self, g, seed=None):
        """New episodes in group g; with a seed, its envs first get the task streams of that seed."""
        if seed is None:
            self._push(RESET, g)
        else:
            self._push(RESET_SEEDED, g, seed)
        self.pending += 1

    def submit_reset_some(self, g):
        """New episodes in the envs of group g whose reset_op is 1 (2: reseeded from reset_seed
        first); the others keep running (protocol v3)."""
        self._push(RESET_SOME, g)
        self.pending += 1

    def collect(self, timeout=30.0):
        """Next completed group (its request's kind in self.last_kind); raises RuntimeError on a refused request, ServerError if the server died."""
        self.check_owner()
        ring = self.base + self.completions
        r = _load8(ring + 64, RELAXED)
        ready = lambda: _load8(ring, ACQUIRE) != r
        deadline = time.monotonic() + timeout
        spin_end = time.monotonic() + SPIN_S
        while not ready() and time.monotonic() < spin_end:
            pass
        while not ready():
            _add4(self.base + 260, 1, SEQ_CST)
            seq = _load4(self.base + 256, ACQUIRE)
            if not ready():
                ts = _Timespec(0, int(SLICE_S * 1e9))
                _libc.syscall(SYS_FUTEX, ctypes.c_void_p(self.base + 256), FUTEX_WAIT, seq, ctypes.byref(ts), None, 0)
            _add4(self.base + 260, 0xFFFFFFFF, RELAXED)  # -1
            if ready():
                break
            self.check()
            if time.monotonic() > deadline:
                raise ServerError(f"{self.who()} did not answer within {timeout} s")
        off = self.completions + 128 + (r % RING_SLOTS) * 256
        kind, group, _, status = struct.unpack_from("<IiQI", self.mm, off)
        message = bytes(self.mm[off + 24:off + 256]).split(b"\0", 1)[0].decode()
        _store8(ring + 64, r + 1, RELEASE)
        self.pending -= 1
        self.last_kind = kind
        if status != 0:
            raise RuntimeError(f"{self.who()} refused request of group {group}: {message}")
        return group

    def close(self, timeout=5.0):
        if os.getpid() != self.owner:  # a forked child's copy: nothing of it is ours
            return
        if _load4(self.base, ACQUIRE) != 1 or not _alive(self.pid, self.start):
            return
        self._push(CLOSE, -1)
        deadline = time.monotonic() + timeout
        while _load4(self.base + 128, ACQUIRE) == os.getpid() and time.monotonic() < deadline:
            time.sleep(0.001)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--name", required=True, help="server name (navenv-server --name)")
    ap.add_argument("--steps", type=int, default=1000, help="steps per env")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random actions")
    ap.add_argument("--reset-seed", type=int, default=None,
                    help="reseed the server's envs with this seed at the first reset (protocol v2)")
    ap.add_argument("--connect-timeout", type=float, default=5.0)
    a = ap.parse_args()
    try:
        c = Client(a.name, a.connect_timeout)
        low, high = np.array(c.spec["action_low"]), np.array(c.spec["action_high"])
        outcomes = c.spec["outcomes"]
        # same-step: an ended env's row already holds the next episode; next-step: its next
        # step starts it; disabled: this client resets it (reset_some).
        disabled = c.spec["autoreset"] == "disabled"
        rng = np.random.default_rng(a.seed)
        print(f"connected to {c.who()}: {c.spec['num_envs']} envs in {len(c.groups)} groups, "
              f"obs_dim {c.spec['obs_dim']}, autoreset {c.spec['autoreset']}")
        for g in range(len(c.groups)):
            c.submit_reset(g, a.reset_seed)
        while c.pending:
            c.collect()
        counts = dict.fromkeys(outcomes[1:], 0)
        done = [0] * len(c.groups)
        for g, v in enumerate(c.groups):
            v["actions"][:] = rng.uniform(low, high, v["actions"].shape)
            c.submit_step(g)
        while c.pending:
            g = c.collect()
            v = c.groups[g]
            if c.last_kind == RESET_SOME:
                v["actions"][:] = rng.uniform(low, high, v["actions"].shape)
                c.submit_step(g)
                continue
            ended = v["terminated"] | v["truncated"]
            for i in np.flatnonzero(ended):
                name = outcomes[v["outcome"][i]]
                counts[name] += 1
                print(f"env {v['env_id'][i]} task {v['task_id'][i]}: {name} after {v['episode_length'][i]} steps, "
                      f"return {v['episode_return'][i]:.2f}, cost {v['episode_cost'][i]:.2f}")
            done[g] += 1
            if done[g] >= a.steps:
                continue
            if disabled and ended.any():  # its next step follows once this reset is back
                v["reset_op"][:] = ended
                c.submit_reset_some(g)
                continue
            v["actions"][:] = rng.uniform(low, high, v["actions"].shape)
            c.submit_step(g)
        print(f"{a.steps} steps per env, {c.spec['num_envs']} envs: {sum(counts.values())} episodes "
              + ", ".join(f"{n} {k}" for k, n in counts.items()))
        c.close()
    except (ServerError, RuntimeError) as e:
        print(f"navenv_client.py: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
