"""A forked child's copy of an env (protocol::Client, util::ChildProcess, protocol/python/navenv_client.py):
over a server it refuses every call, naming both pids, and its close, garbage collection and
normal exit leave the parent's session, server and segment alone; an in-process env holds nothing
of other processes, so the child's copy is its own (copy-on-write memory) and steps."""
import os
import subprocess
import sys
import textwrap

import pytest

from conftest import PACKAGE_DIR, SAFETY, SKIP_REASON, SOURCE_DIR, no_segment

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)


def run(body):
    """Runs body in a fresh interpreter (so its children exit normally: sys.exit, finalizers)."""
    code = textwrap.dedent(f"""
        import gc, os, sys
        sys.path.insert(0, {PACKAGE_DIR!r})
        sys.path.insert(0, {os.path.join(SOURCE_DIR, "protocol", "python")!r})
        import numpy as np
        import navenv
        SAFETY = {SAFETY!r}

        def in_child(check):
            # Forks; the child runs check() and exits normally (sys.exit: finalizers, GC, atexit).
            pid = os.fork()
            if pid == 0:
                try:
                    check()
                    code = 0
                except BaseException as e:
                    print("child failed:", repr(e), flush=True)
                    code = 1
                sys.exit(code)
            _, status = os.waitpid(pid, 0)
            assert os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0, status
    """) + textwrap.dedent(body)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, f"exit {r.returncode}:\n{r.stdout}\n{r.stderr[-3000:]}"
    return r.stdout


def test_a_forked_child_cannot_use_the_parents_served_env_and_leaves_it_alone():
    out = run("""
        with navenv.spawn_server(SAFETY, 4, groups=2) as srv:
            envs = srv.connect(timeout=10)
            envs.reset(seed=1)
            before = envs.step(np.zeros((4, 2), np.float32))[0]
            parent = os.getpid()

            def check():
                me = os.getpid()
                for call in (lambda: envs.step(np.zeros((4, 2), np.float32)), lambda: envs.reset(),
                             lambda: envs.send(0, np.zeros((2, 2), np.float32)),
                             lambda: envs.reset(options={"reset_mask": np.ones(4, bool)})):
                    try:
                        call()
                        raise AssertionError("a call of the forked child's copy went through")
                    except RuntimeError as e:
                        assert (f"this client of navenv server '{srv.name}' (pid {srv.pid}) was made by pid "
                                f"{parent}; a forked child (pid {me}) cannot use it") in str(e), e
                try:
                    srv.stop()
                    raise AssertionError("the child stopped the parent's server")
                except RuntimeError as e:
                    assert f"was made by pid {parent}; a forked child (pid {me})" in str(e), e
                envs.close()  # silent: the session is the parent's
                del envs_ref[:]
                gc.collect()
                # and sys.exit inside the with-block: spawn_server's cleanup runs in the child too

            envs_ref = [envs]
            in_child(check)
            in_child(lambda: None)  # the child's exit from inside spawn_server's block
            assert srv.running(), "the child's exit stopped the server"
            assert os.path.exists(f"/dev/shm/navenv-{srv.name}")
            # The parent's session goes on, as if nothing had happened.
            after = envs.step(np.zeros((4, 2), np.float32))[0]
            twin = navenv.make_vec(SAFETY, 4, groups=2)
            twin.reset(seed=1)
            twin.step(np.zeros((4, 2), np.float32))
            assert np.array_equal(after, twin.step(np.zeros((4, 2), np.float32))[0])
            envs.close()
            print("ok", srv.name)
    """)
    name = out.split()[-1]
    assert out.startswith("ok") and no_segment(name)


def test_a_forked_child_steps_its_own_copy_of_an_in_process_env():
    run("""
        envs = navenv.make_vec(SAFETY, 3, seed=2)
        envs.reset()
        z = np.zeros((3, 2), np.float32)
        twin = navenv.make_vec(SAFETY, 3, seed=2)
        twin.reset()

        def check():
            for _ in range(20):
                envs.step(z)
            envs.close()
        in_child(check)
        # The parent's env did not move: the child stepped its own copy.
        assert np.array_equal(envs.step(z)[0], twin.step(z)[0])
    """)


def test_the_reference_client_of_scripts_refuses_in_a_forked_child():
    run("""
        import navenv_client
        with navenv.spawn_server(SAFETY, 4, groups=2) as srv:
            c = navenv_client.Client(srv.name)
            for g in range(2):
                c.submit_reset(g)
            while c.pending:
                c.collect()
            parent = os.getpid()

            def check():
                for call in (lambda: c.submit_step(0), lambda: c.collect(timeout=1)):
                    try:
                        call()
                        raise AssertionError("a call of the forked child's copy went through")
                    except RuntimeError as e:
                        assert f"was made by pid {parent}; a forked child (pid {os.getpid()})" in str(e), e
                c.close()
            in_child(check)
            for g in range(2):  # the parent's session goes on
                c.submit_step(g)
            while c.pending:
                c.collect()
            c.close()
    """)
