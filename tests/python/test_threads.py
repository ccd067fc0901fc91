"""One call at a time per env (python/src/env_module.cpp, Core::enter; python/navenv/vector.py,
_one_call): a call from a second thread while one runs is refused with RuntimeError at once, in
this process and over a server, for every call, close() included; nothing crashes and no step is
half-done (the accepted steps give a twin's bytes)."""
import os
import signal
import subprocess
import sys
import textwrap
import threading

import numpy as np
import pytest

from conftest import PACKAGE_DIR, SAFETY, SKIP_REASON, as_bytes

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)
import navenv  # noqa: E402

INSIDE = "another thread is inside"


def calls(envs):
    """Every call of a VectorEnv, with valid arguments."""
    n = envs.num_envs
    z = np.zeros((n, 2), np.float32)
    return {"step": lambda: envs.step(z), "reset": lambda: envs.reset(),
            "reset_mask": lambda: envs.reset(options={"reset_mask": np.ones(n, np.bool_)}),
            "send": lambda: envs.send(0, z[:envs.groups[0][1]]), "recv": lambda: envs.recv(),
            "close": lambda: envs.close()}


class GatedCore:
    """A core whose step() waits for `gate` once it is inside (the claim held by VectorEnv), and
    whose step_result() (VectorEnv.step's one C++ call, which claims the core itself) waits
    holding the claim as the C++ call holds it across its step."""

    def __init__(self, core):
        self._c, self.entered, self.gate = core, threading.Event(), threading.Event()

    def __getattr__(self, name):
        return getattr(self._c, name)

    def step(self, actions):
        self.entered.set()
        self.gate.wait(30)
        return self._c.step(actions)

    def step_result(self, actions, result):
        self._c.enter("step()")
        try:
            self.entered.set()
            self.gate.wait(30)
            return self._c.step_result(actions, result)
        finally:
            self._c.leave()


def in_thread(call):
    """Runs call() in a thread: (thread, errors)."""
    errors = []

    def run():
        try:
            call()
        except Exception as e:  # noqa: BLE001 - reported by the caller
            errors.append(e)
    t = threading.Thread(target=run)
    t.start()
    return t, errors


@pytest.mark.parametrize("where", ["in-process", "server"])
def test_every_call_is_refused_while_another_thread_is_inside_step(where):
    with navenv.spawn_server(SAFETY, 4, groups=2) as srv:
        envs = navenv.make_vec(SAFETY, 4, groups=2) if where == "in-process" else srv.connect(timeout=30)
        envs.reset()
        real = envs._core
        envs._core = gated = GatedCore(real)
        t, errors = in_thread(lambda: envs.step(np.zeros((4, 2), np.float32)))
        try:
            assert gated.entered.wait(30)
            for name, call in calls(envs).items():
                with pytest.raises(RuntimeError, match=rf"navenv: .*\(\): {INSIDE} step\(\) of this env"):
                    call()
            assert not envs.closed
        finally:
            gated.gate.set()
            t.join(30)
        assert not t.is_alive() and not errors, errors
        envs._core = real
        envs.step(np.zeros((4, 2), np.float32))
        envs.close()
        assert envs.closed


@pytest.mark.parametrize("what", ["step", "step_result"])
def test_the_core_refuses_a_second_thread_while_its_step_waits_for_a_server(what):
    # The C++ side alone (navenv._env.Remote), its step waiting on a stopped server, GIL released;
    # step_result (VectorEnv.step's one call: the step, then its results, for a server of one
    # group) claims the core as step does.
    with navenv.spawn_server(SAFETY, 4, groups=2 if what == "step" else 1) as srv:
        envs = srv.connect(timeout=30)
        envs.reset()
        core = envs._core
        z4 = np.zeros((4, 2), np.float32)
        stepper = (lambda: core.step(z4)) if what == "step" else (lambda: core.step_result(z4, envs._all_result))
        os.kill(srv.pid, signal.SIGSTOP)
        try:
            t, errors = in_thread(stepper)
            for _ in range(3000):  # until the stepper holds the core
                try:
                    core.enter("probe")
                    core.leave()
                except RuntimeError as e:
                    assert f"navenv: probe: {INSIDE} step() of this env" in str(e)
                    break
                t.join(0.001)
            else:
                pytest.fail("the stepper never held the core")
            z = np.zeros((4, 2), np.float32)
            for call in (lambda: core.step(z), core.reset, core.close, lambda: core.send(0, z[:2]), core.recv,
                         lambda: core.reset_some(np.ones(4, np.uint8), np.zeros(4, np.uint64))):
                with pytest.raises(RuntimeError, match=INSIDE):
                    call()
            assert not core.closed
        finally:
            os.kill(srv.pid, signal.SIGCONT)
        t.join(30)
        assert not t.is_alive() and not errors, errors
        envs.close()
        again = srv.connect(timeout=5)  # the session ended cleanly
        again.reset()
        again.close()


def race(envs, steps=150):
    """Two threads step (and one of them then closes) envs; returns (accepted steps, refusals)."""
    z = np.zeros((envs.num_envs, 2), np.float32)
    accepted, refused, other = [0, 0], [0], []

    def worker(k):
        for _ in range(steps):
            try:
                envs.step(z)
                accepted[k] += 1
            except RuntimeError as e:
                if INSIDE not in str(e):
                    other.append(e)
                refused[0] += 1
    threads = [threading.Thread(target=worker, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not other, other
    return sum(accepted), refused[0]


@pytest.mark.parametrize("where", ["in-process", "server"])
def test_two_stepping_threads_give_whole_steps(where):
    # The fault: two threads' steps interleaved (elapsed_step wrong in 197 of 2,000 envs; over a
    # server "3 requests in flight" and a false timeout). Zero actions: the order of the accepted
    # steps does not matter, only that each is whole.
    n = 500 if where == "in-process" else 64
    z = np.zeros((n, 2), np.float32)
    with navenv.spawn_server(SAFETY, n, groups=2, seed=3) as srv:
        envs = navenv.make_vec(SAFETY, n, seed=3) if where == "in-process" else srv.connect(timeout=30)
        envs.reset()
        accepted, refused = race(envs)
        last = as_bytes(envs.step(z))
        envs.close()
    assert accepted + refused == 300 and accepted > 0
    twin = navenv.make_vec(SAFETY, n, seed=3)
    twin.reset()
    for _ in range(accepted):
        twin.step(z)
    assert as_bytes(twin.step(z)) == last


def test_close_while_another_thread_steps_never_crashes():
    # The fault: close() freed the VecEnv under a step that had released the GIL (a segfault in 5 of
    # 5 runs). In a child process, so that a crash is a failure here, not the end of pytest.
    code = textwrap.dedent(f"""
        import sys, threading
        sys.path.insert(0, {PACKAGE_DIR!r})
        import numpy as np, navenv
        refused = 0
        for round in range(5):
            envs = navenv.make_vec({SAFETY!r}, 2000)
            envs.reset()
            z = np.zeros((2000, 2), np.float32)
            def stepper():
                for _ in range(30):
                    try:
                        envs.step(z)
                    except RuntimeError as e:  # closed between two steps
                        assert "closed env" in str(e), e
                        return
            t = threading.Thread(target=stepper)
            t.start()
            while not envs.closed:
                try:
                    envs.close()
                except RuntimeError as e:
                    assert "another thread is inside" in str(e), e
                    refused += 1
            t.join()
        print("refused", refused)
    """)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"exit {r.returncode}: {r.stderr[-2000:]}"
    assert "refused" in r.stdout
