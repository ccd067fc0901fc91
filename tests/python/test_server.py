"""navenv.connect and navenv.spawn_server: the same bytes as in this process, every failure of
the server reported (ServerError, never a hang), the server freed and no segment left behind;
and protocol/python/navenv_client.py (protocol v3) against a real server."""
import gc
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time

import numpy as np
import pytest

from conftest import PACKAGE_DIR, SAFETY, SKIP_REASON, SOURCE_DIR, action_table, as_bytes, no_segment, rollout

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402


def merge(infos, counts):
    """One infos dict from the infos of consecutive row groups: a key absent in a group (an
    episode ended elsewhere) is zeros there, masks False, as one whole step would have it."""
    out = {}
    for k in sorted(set().union(*infos)):
        proto = next(i[k] for i in infos if k in i)
        if isinstance(proto, dict):
            out[k] = merge([i.get(k, {}) for i in infos], counts)
            continue
        out[k] = np.concatenate([i[k] if k in i else np.zeros((c,) + proto.shape[1:], proto.dtype)
                                 for i, c in zip(infos, counts)])
    return out


def group_rollout(envs, table):
    """as_bytes of a rollout driven by send/recv of each group, reassembled into whole steps."""
    out = [as_bytes(envs.reset(seed=5))]
    counts = [c for _, c in envs.groups]
    for a in table:
        for g, (first, count) in enumerate(envs.groups):
            envs.send(g, a[first:first + count])
        parts = sorted((envs.recv() for _ in envs.groups), key=lambda r: r[0])
        res = tuple(np.concatenate([p[i] for p in parts]) for i in range(1, 5))
        out.append(as_bytes(res + (merge([p[5] for p in parts], counts),)))
    return out


@pytest.mark.parametrize("groups, threads", [(1, 1), (3, 2)])
@pytest.mark.parametrize("mode", ["next-step", "same-step", "disabled"])
def test_server_gives_the_bytes_of_the_process(groups, threads, mode):
    table = action_table(200, 6, seed=9)
    disabled = mode == "disabled"
    local = rollout(navenv.make_vec(SAFETY, 6, seed=2, autoreset_mode=mode), table, reset_disabled=disabled)
    local_seeded = rollout(navenv.make_vec(SAFETY, 6, seed=2, autoreset_mode=mode), table, seed=11,
                           reset_disabled=disabled)
    listed = [4, None, 2**64 - 1, 0, None, 9]
    twin = navenv.make_vec(SAFETY, 6, seed=2, autoreset_mode=mode)
    twin.reset(seed=3)
    local_listed = rollout(twin, table, seed=listed, reset_disabled=disabled)
    with navenv.spawn_server(SAFETY, 6, groups=groups, seed=2, threads=threads, autoreset_mode=mode) as srv:
        with srv.connect() as envs:
            assert envs.num_groups == groups and envs.navenv_spec["seed"] == 2
            assert envs.navenv_spec["protocol_version"] == navenv.protocol_version == 3
            assert envs.metadata["autoreset_mode"] is navenv.parse_autoreset_mode(mode)
            assert rollout(envs, table, reset_disabled=disabled) == local
            assert rollout(envs, table, seed=11, reset_disabled=disabled) == local_seeded  # per-env seeds
        with srv.connect(copy=False) as envs:
            # Views of the segment: compare only what a mask says is there.
            r = envs.reset(seed=11)
            assert as_bytes(r[0]) == as_bytes(navenv.make_vec(SAFETY, 6, autoreset_mode=mode).reset(seed=11)[0])
        with srv.connect() as envs:  # seeds for some envs; the others go on with their streams
            envs.reset(seed=3)
            assert rollout(envs, table, seed=listed, reset_disabled=disabled) == local_listed
    if groups > 1 and not disabled:
        local_groups = group_rollout(navenv.make_vec(SAFETY, 6, seed=2, groups=groups, autoreset_mode=mode), table)
        with navenv.spawn_server(SAFETY, 6, groups=groups, seed=2, autoreset_mode=mode) as srv, srv.connect() as envs:
            assert group_rollout(envs, table) == local_groups


def test_reset_mask_over_the_server():
    table = action_table(150, 5, seed=2)
    local = navenv.make_vec(SAFETY, 5, seed=1, autoreset_mode="disabled")
    with navenv.spawn_server(SAFETY, 5, groups=2, seed=1, autoreset_mode="disabled") as srv, srv.connect() as envs:
        assert as_bytes(envs.reset(seed=[1, 2, 3, 4, 5])) == as_bytes(local.reset(seed=[1, 2, 3, 4, 5]))
        for t, a in enumerate(table):
            r1, r2 = envs.step(a), local.step(a)
            assert as_bytes(r1) == as_bytes(r2)
            ended = r1[2] | r1[3]
            if ended.any():
                with pytest.raises(ValueError, match="its episode has ended and autoreset is disabled"):
                    envs.step(a)
                seeds = [t if e else None for e in ended]
                opts = {"reset_mask": ended.copy()}
                assert as_bytes(envs.reset(seed=seeds, options=opts)) == as_bytes(local.reset(seed=seeds, options=opts))


def test_spec_matches_in_process():
    local = navenv.make_vec(SAFETY, 3, split="val", order="ordered", seed=4).navenv_spec
    with navenv.spawn_server(SAFETY, 3, split="val", order="ordered", seed=4) as srv, srv.connect() as envs:
        remote = envs.navenv_spec
    for k, v in local.items():
        assert remote[k] == v, k


def test_copy_false_views_the_segment():
    with navenv.spawn_server(SAFETY, 4, seed=1) as srv, srv.connect(copy=False) as envs:
        obs0, _ = envs.reset()
        obs1, *_ = envs.step(np.zeros((4, 2), np.float32))
        assert np.shares_memory(obs0, obs1)  # the group's obs array in the segment
        envs.send(0, np.ones((4, 2), np.float32))
        g, obs2, *_ = envs.recv()
        assert g == 0 and np.shares_memory(obs2, obs0)


def test_close_and_drop_free_the_server():
    with navenv.spawn_server(SAFETY, 2) as srv:
        a = srv.connect(timeout=1.0)
        with pytest.raises(navenv.ServerError, match="already has a client attached"):
            srv.connect(timeout=1.0)
        a.close()
        b = srv.connect(timeout=1.0)
        b.reset()
        del b
        gc.collect()
        c = srv.connect(timeout=1.0)  # the dropped env freed it
        c.reset()
        c.step(np.zeros((2, 2), np.float32))
        c.close()
        name = srv.name
        assert not no_segment(name)
    assert no_segment(name)


def test_bad_actions_over_the_server_change_nothing():
    table = action_table(30, 4)
    local = navenv.make_vec(SAFETY, 4, seed=3)
    local.reset()
    with navenv.spawn_server(SAFETY, 4, groups=2, seed=3) as srv, srv.connect() as envs:
        envs.reset()
        bad = table[0].copy()
        bad[3, 0] = np.inf
        with pytest.raises(ValueError, match="env 3: non-finite action"):
            envs.step(bad)
        with pytest.raises(ValueError, match="env 3: non-finite action"):
            envs.send(1, bad[2:])
        with pytest.raises(ValueError, match=r"shape \(3, 2\), expected \(2, 2\)"):
            envs.send(0, bad[:3])
        with pytest.raises(ValueError, match="cannot be cast"):
            envs.step(table[0].astype(np.complex64))
        for a in table:
            assert np.array_equal(envs.step(a)[0], local.step(a)[0])


def test_connect_to_nothing_raises_server_error():
    with pytest.raises(navenv.ServerError, match="navenv server 'py-nobody-here' not available after 0.2 s"):
        navenv.connect("py-nobody-here", timeout=0.2)
    with pytest.raises(ValueError, match="only letters"):
        navenv.connect("bad/name", timeout=0.2)


def test_killed_server_raises_server_error():
    with navenv.spawn_server(SAFETY, 4) as srv:
        envs = srv.connect(timeout=1.0)
        envs.reset()
        os.kill(srv.pid, signal.SIGKILL)
        with pytest.raises(navenv.ServerError, match=rf"navenv server '{srv.name}' \(pid {srv.pid}\) died"):
            for _ in range(1000):  # a step may still land before the kill takes effect
                envs.step(np.zeros((4, 2), np.float32))
        with pytest.raises(navenv.ServerError, match="died"):  # and stays broken
            envs.reset()
        envs.close()
        name = srv.name
    assert no_segment(name)  # spawn_server removed the killed server's segment


def test_stopped_server_raises_server_error_within_the_timeout():
    ticks = [0]
    done = threading.Event()

    def tick():  # runs only while the main thread has released the GIL
        while not done.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    with navenv.spawn_server(SAFETY, 4) as srv:
        envs = srv.connect(timeout=0.5)
        envs.reset()
        os.kill(srv.pid, signal.SIGSTOP)
        t = threading.Thread(target=tick)
        t.start()
        try:
            before = ticks[0]
            with pytest.raises(navenv.ServerError, match=rf"'{srv.name}' \(pid {srv.pid}\) did not answer within 0.5 s"):
                envs.step(np.zeros((4, 2), np.float32))
            during = ticks[0] - before
            done.set()
            t.join()
            assert during > 20, "the step held the GIL while it waited"
            envs.close()  # does not wait a second time
        finally:
            os.kill(srv.pid, signal.SIGCONT)
        name = srv.name
    assert no_segment(name)


def test_spawn_server_cleans_up_after_an_exception():
    with pytest.raises(KeyError):
        with navenv.spawn_server(SAFETY, 2) as srv:
            name, pid = srv.name, srv.pid
            raise KeyError("boom")
    assert no_segment(name)
    assert not os.path.exists(f"/proc/{pid}") or open(f"/proc/{pid}/stat").read().split()[2] in "ZX"


def test_spawn_server_failures(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    with pytest.raises(navenv.ServerError, match="exited with status 1 before serving: .*bad.json"):
        with navenv.spawn_server(str(bad), 2):
            pass
    with pytest.raises(FileNotFoundError, match="navenv-server not found at /nonexistent/navenv-server"):
        with navenv.spawn_server(SAFETY, 2, server="/nonexistent/navenv-server"):
            pass
    with pytest.raises(ValueError, match="only letters"):
        with navenv.spawn_server(SAFETY, 2, name="a b"):
            pass


def test_server_dies_with_the_python_process():
    code = textwrap.dedent(f"""
        import sys, time
        sys.path.insert(0, {PACKAGE_DIR!r})
        import navenv
        with navenv.spawn_server({SAFETY!r}, 2) as srv:
            print(srv.pid, srv.name, flush=True)
            time.sleep(60)
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    pid, name = p.stdout.readline().split()
    p.kill()
    p.wait()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and (os.path.exists(f"/proc/{pid}") or not no_segment(name)):
        time.sleep(0.02)
    assert not os.path.exists(f"/proc/{pid}"), "the server outlived its parent"
    assert no_segment(name)  # it got SIGTERM and removed its segment


def test_navenv_client_script_speaks_protocol_v3():
    with navenv.spawn_server(SAFETY, 4, groups=2, seed=1, autoreset_mode="same-step") as srv:
        r = subprocess.run([sys.executable, os.path.join(SOURCE_DIR, "protocol", "python", "navenv_client.py"),
                            "--name", srv.name, "--steps", "300", "--reset-seed", "7"],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, r.stderr
        assert "300 steps per env, 4 envs:" in r.stdout
    # Its seeded reset (protocol v2's, navenv-server --seed's streams) is that of a VecEnv of seed 7.
    _, local = navenv.make_vec(SAFETY, 4, seed=7).reset()
    first = {}
    for line in r.stdout.splitlines():
        if line.startswith("env "):
            env, task = int(line.split()[1]), int(line.split()[3].rstrip(":"))
            first.setdefault(env, task)
    assert first == {e: local["task_id"][e] for e in range(4)}


@pytest.mark.parametrize("timeout", [float("nan"), float("inf"), -1.0, 0, 2e6, "5", None, True])
def test_bad_timeouts_are_refused_naming_the_argument(timeout):
    # spawn_server(timeout=nan) was accepted and would have waited for ever.
    message = r"timeout must be a number of seconds in \(0, 1e6\]"
    with pytest.raises(ValueError, match=message):
        navenv.connect("py-nobody-here", timeout=timeout)
    with pytest.raises(ValueError, match=message):
        with navenv.spawn_server(SAFETY, 2, timeout=timeout):
            pass
    if timeout == 2e6:  # one server is enough for the rest
        with navenv.spawn_server(SAFETY, 2) as srv:
            with pytest.raises(ValueError, match=message):
                srv.connect(timeout=timeout)
            with pytest.raises(ValueError, match=message):
                srv.stop(timeout=float("nan"))
            assert srv.running()


def test_spawn_server_refuses_num_envs_beyond_the_limit():
    with pytest.raises(ValueError, match=rf"num_envs must be >= 1 and <= {navenv.MAX_ENVS}"):
        with navenv.spawn_server(SAFETY, 10**7):
            pass
