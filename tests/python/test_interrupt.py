"""Ctrl-C while a Python client waits (protocol::ClientOptions::interrupt, set by the bindings to
PyErr_CheckSignals): connect to an absent server and a step on a stopped one end with
KeyboardInterrupt within a fraction of a second instead of at the timeout; the served env is then
closed cleanly (its session ended, the server free for the next client)."""
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from conftest import PACKAGE_DIR, SAFETY, SKIP_REASON

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402


def python(body):
    code = f"import sys\nsys.path.insert(0, {PACKAGE_DIR!r})\n" + textwrap.dedent(body)
    return subprocess.Popen([sys.executable, "-u", "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def interrupt(p, after=None):
    """SIGINT to p once it printed `after`; (returncode, stdout, stderr), failing if p does not end
    within 5 s of the signal (the timeouts it waits on are 60 s and more)."""
    lines = []
    if after:
        for line in p.stdout:
            lines.append(line)
            if line.strip() == after:
                break
    time.sleep(0.3)  # into the wait
    p.send_signal(signal.SIGINT)
    try:
        out, err = p.communicate(timeout=5)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()
        pytest.fail("SIGINT did not end the wait within 5 s")
    return p.returncode, "".join(lines) + out, err


def test_ctrl_c_ends_a_connect_to_an_absent_server():
    p = python("""
        import navenv
        print("connecting", flush=True)
        navenv.connect("py-absent-server", timeout=60)
    """)
    code, out, err = interrupt(p, "connecting")
    assert code != 0 and "KeyboardInterrupt" in err, (code, err)


def test_ctrl_c_ends_a_step_on_a_stopped_server_and_closes_the_session():
    with navenv.spawn_server(SAFETY, 4, groups=2) as srv:
        p = python(f"""
            import numpy as np, navenv
            envs = navenv.connect({srv.name!r}, timeout=100)
            envs.reset()
            print("ready", flush=True)
            sys.stdin.readline()
            print("stepping", flush=True)
            try:
                envs.step(np.zeros((4, 2), np.float32))
            except KeyboardInterrupt:
                try:
                    envs.step(np.zeros((4, 2), np.float32))
                except navenv.ServerError as e:
                    print("after:", e, flush=True)
                envs.close()
                print("closed", flush=True)
                sys.exit(3)
        """)
        assert p.stdout.readline().strip() == "ready"
        os.kill(srv.pid, signal.SIGSTOP)
        try:
            p.stdin.write("go\n")
            p.stdin.flush()
            code, out, err = interrupt(p, "stepping")
        finally:
            os.kill(srv.pid, signal.SIGCONT)
        assert code == 3, (code, out, err)
        assert f"after: navenv server '{srv.name}': a wait for it was interrupted" in out
        assert "closed" in out
        envs = srv.connect(timeout=5)  # the interrupted session was ended: the slot is free
        envs.reset()
        envs.close()


def test_ctrl_c_while_spawn_server_waits_stops_the_server(tmp_path):
    # A server that never serves: navenv-server replaced by a script that sleeps.
    fake = tmp_path / "navenv-server"
    pidfile = tmp_path / "pid"
    fake.write_text(f"#!/bin/sh\necho $$ > {pidfile}\nexec sleep 100\n")
    fake.chmod(0o755)
    p = python(f"""
        import navenv
        print("spawning", flush=True)
        with navenv.spawn_server({SAFETY!r}, 2, server={str(fake)!r}, timeout=60, log={str(tmp_path / "log")!r}) as s:
            pass
    """)
    code, out, err = interrupt(p, "spawning")
    assert code != 0 and "KeyboardInterrupt" in err, (code, err)
    pid = int(pidfile.read_text())
    deadline = time.monotonic() + 5
    while os.path.exists(f"/proc/{pid}") and time.monotonic() < deadline:
        time.sleep(0.02)
    assert not os.path.exists(f"/proc/{pid}"), "the server outlived the interrupted spawn_server"
