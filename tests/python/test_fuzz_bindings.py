"""Fuzz-style test of the bindings (navenv._env through navenv.VectorEnv, and the module's own
functions): two threads make random calls, in random order, with arrays of random shapes, dtypes,
strides and values, on shared in-process and served envs (closing them, too, while the other
thread may be inside a call). Every call either works or raises a clean Python exception of the
kinds the API documents; nothing crashes (the fuzzing runs in a child interpreter, so a crash is
this test's failure, with its signal). Deterministic seeds; bounded to about 2 x 12 s."""
import os
import subprocess
import sys
import textwrap

import pytest

from conftest import PACKAGE_DIR, SAFETY, SKIP_REASON

if SKIP_REASON:
    pytest.skip(SKIP_REASON, allow_module_level=True)

SECONDS = float(os.environ.get("NAVENV_FUZZ_SECONDS", "12"))

FUZZER = textwrap.dedent(r"""
    import collections, faulthandler, random, sys, threading, time
    faulthandler.enable()
    sys.path.insert(0, PACKAGE_DIR)
    import numpy as np
    import navenv
    from navenv import _env

    DTYPES = [np.float32, np.float64, np.float16, np.int8, np.int32, np.int64, np.uint8, np.uint64, np.bool_,
              np.complex64, object, "U3", "V8", [("a", np.float32), ("b", np.float32)]]
    VALUES = [0.0, 1.0, -3.5, 1e39, -1e300, float("nan"), float("inf"), 2**70, 7]
    # What the API raises for a bad call (VectorEnv: ValueError, RuntimeError and its ServerError);
    # a call straight into navenv._env may also get pybind11's TypeError for an argument it cannot
    # convert.
    CLEAN_API = (ValueError, RuntimeError)
    CLEAN_RAW = CLEAN_API + (TypeError,)

    def array(rng, rows, cols):
        # An array near (rows, cols): sometimes another shape, dtype, order or stride, or no array.
        r = rng.random()
        if r < 0.05:
            return rng.choice([None, "actions", 3, [[1, 2]], [[0.5, 0.1]] * rows])
        shape = (rows, cols)
        if r < 0.25:
            shape = tuple(rng.randint(0, rows + 2) for _ in range(rng.randint(0, 3)))
        dtype = np.float32 if rng.random() < 0.5 else rng.choice(DTYPES)
        try:
            a = np.zeros(tuple(2 * s for s in shape) if rng.random() < 0.3 else shape, dtype=dtype)
        except (TypeError, ValueError):
            a = np.zeros(shape, np.float32)
        if a.dtype.kind in "fiub" and a.size:
            with np.errstate(all="ignore"):
                try:
                    a.flat[rng.randrange(a.size)] = rng.choice(VALUES)
                except (OverflowError, ValueError):
                    pass
        if a.shape != shape and a.ndim == len(shape):
            a = a[tuple(slice(None, None, 2) for _ in shape)]  # a strided view of the right shape
        if rng.random() < 0.1 and a.ndim == 2:
            a = np.asfortranarray(a)
        if rng.random() < 0.05 and a.ndim == 2:
            a = a.T
        if rng.random() < 0.05:
            a.flags.writeable = False
        return a

    class Pool:
        # The envs both threads call: in-process ones and one served env, remade when closed.
        def __init__(self, srv, rng):
            self.srv, self.lock, self.envs = srv, threading.Lock(), []
            for _ in range(3):
                self.envs.append(self.make(rng))

        def make(self, rng):
            if rng.random() < 0.3:
                try:
                    return self.srv.connect(timeout=2)
                except RuntimeError:  # the server's slot is held by the other served env
                    pass
            n = rng.randint(1, 6)
            return navenv.make_vec(SAFETY, n, groups=rng.randint(1, min(n, 3)), seed=rng.randrange(100),
                                   copy=rng.random() < 0.5, autoreset_mode=rng.choice(["next-step", "same-step", "disabled"]))

        def pick(self, rng):
            with self.lock:
                i = rng.randrange(len(self.envs))
                if self.envs[i].closed:
                    self.envs[i] = self.make(rng)
                return self.envs[i]

    def env_call(rng, envs):
        n, k = envs.num_envs, rng.random()
        if k < 0.35:
            return (lambda: envs.step(array(rng, n, 2))), CLEAN_API
        if k < 0.5:
            seed = rng.choice([None, None, 0, 5, -1, 2**64, 2**64 - 1, [1] * n, [None] * n, [1] * (n + 1), "x", 1.5])
            opts = rng.choice([None, None, {}, {"reset_mask": np.ones(n, np.bool_)}, {"reset_mask": np.zeros(n, np.bool_)},
                               {"reset_mask": array(rng, n, 0)}, {"other": 1}, "x"])
            return (lambda: envs.reset(seed=seed, options=opts)), CLEAN_API
        if k < 0.7:
            g = rng.choice([0, 0, 1, 2, -1, envs.num_groups, 1.0, "0"])
            count = envs.groups[g][1] if isinstance(g, int) and 0 <= g < envs.num_groups else 2
            return (lambda: envs.send(g, array(rng, count, 2))), CLEAN_API
        if k < 0.85:
            return envs.recv, CLEAN_API
        if k < 0.9:
            return envs.close, CLEAN_API
        if k < 0.95:
            core = envs._core
            return rng.choice([lambda: core.step(array(rng, n, 2)), lambda: core.reset(rng.choice([None, 3])),
                               lambda: core.reset_some(array(rng, n, 0), array(rng, n, 0)),
                               lambda: core.send(rng.randint(-1, 3), array(rng, 2, 2)), core.recv,
                               lambda: core.fields(rng.randint(-2, 3)), lambda: core.enter("fuzz") or core.leave(),
                               lambda: core.step_result(array(rng, n, 2), rng.choice([envs._all_result, step_result(rng)])),
                               core.leave]), CLEAN_RAW
        return (lambda: envs.step(np.zeros((n, 2), np.float32))), CLEAN_API

    def step_result(rng):
        # A StepResult over random arrays (the names' counts right or not), or what it refuses.
        rows, ni, ne = rng.randint(0, 5), rng.randint(0, 3), rng.randint(0, 2)
        def arrays(k):
            return tuple(array(rng, rows, rng.randint(0, 3)) for _ in range(k + rng.choice([0, 0, 0, 1])))
        names = tuple(rng.choice(["a", "b", "c", 3]) for _ in range(ni))
        try:
            return _env.StepResult(arrays(4 + ni), arrays(1 + ni + ne), arrays(ne),
                                   (array(rng, rows, 0), array(rng, rows, 0), array(rng, rows, 0)),
                                   names, tuple(f"e{j}" for j in range(ne)), [rng.randint(-1, ni)], [rng.randint(-1, ni)],
                                   rng.randint(-1, 3), rng.random() < 0.5, array(rng, rows, 0), array(rng, rows, 0))
        except CLEAN_RAW:
            return None

    def module_call(rng):
        rows = rng.randint(0, 5)
        arrays = tuple(array(rng, rows, rng.randint(0, 3)) for _ in range(rng.randint(0, 3)))
        mask = array(rng, rows, 0)
        r = step_result(rng)
        return rng.choice([lambda: r.build() if r is not None else None,
                           lambda: _env.Clip(array(rng, rows, 2), array(rng, rows, 2))(array(rng, rows, 2)),
                           lambda: _env.copies(arrays, rows), lambda: _env.masked_copies(arrays, mask),
                           lambda: _env.check_timeout("timeout", rng.choice(VALUES)),
                           lambda: _env.shm_path(rng.choice(["", "a b", "x" * 300, "ok"]))])

    def worker(seed, pool, stop, counts, bad):
        rng = random.Random(seed)
        while not stop.is_set():
            if rng.random() < 0.15:
                call, clean, what = module_call(rng), CLEAN_RAW, "module"
            else:
                call, clean = env_call(rng, pool.pick(rng))
                what = "env"
            try:
                call()
                counts["ok"] += 1
            except clean as e:
                counts[type(e).__name__] += 1
            except Exception as e:
                bad.append(f"{what}: {type(e).__name__}: {e}")

    seed = int(sys.argv[1])
    with navenv.spawn_server(SAFETY, 4, groups=2) as srv:
        pool = Pool(srv, random.Random(seed))
        stop, counts, bad = threading.Event(), collections.Counter(), []
        threads = [threading.Thread(target=worker, args=(seed * 10 + k, pool, stop, counts, bad)) for k in range(2)]
        for t in threads:
            t.start()
        time.sleep(SECONDS)
        stop.set()
        for t in threads:
            t.join(60)
        assert not any(t.is_alive() for t in threads), "a fuzzing thread hangs"
        for e in pool.envs:
            e.close()
    print(dict(counts))
    for b in sorted(set(bad))[:20]:
        print("UNCLEAN", b)
    sys.exit(1 if bad else 0)
""")


@pytest.mark.parametrize("seed", [1, 2])
def test_random_calls_from_two_threads_raise_clean_exceptions(seed):
    code = f"PACKAGE_DIR = {PACKAGE_DIR!r}\nSAFETY = {SAFETY!r}\nSECONDS = {SECONDS!r}\n" + FUZZER
    r = subprocess.run([sys.executable, "-c", code, str(seed)], capture_output=True, text=True,
                       timeout=SECONDS + 120)
    assert r.returncode == 0, f"exit {r.returncode}:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    assert "'ok'" in r.stdout and "ValueError" in r.stdout


def test_the_module_helpers_refuse_what_is_not_an_array():
    # Found by the fuzzer above: a str among the arrays was read as an ndarray (segfault).
    import numpy as np
    from navenv import _env
    for bad in ("actions", 3, None, [[1.0, 2.0]]):
        with pytest.raises(ValueError, match="expected numpy arrays, got"):
            _env.copies((np.zeros((1, 3), np.float32), bad), 1)
        with pytest.raises(ValueError, match="expected numpy arrays, got"):
            _env.masked_copies((bad,), np.ones(1, np.bool_))
        with pytest.raises(ValueError, match="expected numpy arrays, got"):
            ok = np.zeros(1, np.float32)
            flags = (np.zeros(1, np.uint8), np.zeros(1, np.uint8), np.zeros(1, np.int32))
            _env.StepResult((bad, ok, ok, ok), (ok,), (), flags, (), (), [], [], 0, False,
                            np.ones(1, np.bool_), np.ones(1, np.bool_))
