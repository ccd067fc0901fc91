#!/usr/bin/python3
"""The Python vector env against the C++ figures, alternated in one run, random actions
(a table drawn before timing, uniform over the action box, cycled, as navenv-env-bench does):

  in-process: navenv.make_vec(...).step() on --cpu against `navenv-env-bench` on the same CPU,
              in same-step and next-step autoreset, and (with Gymnasium, --gymnasium) next-step
              under Gymnasium's RecordEpisodeStatistics and ClipAction wrappers;
  server:     navenv.spawn_server(..., cpu=--server-cpu) driven from this process on
              --client-cpu against `navenv-shm-bench` with the same CPUs (its served rate):
              one group with step(), and two groups of N/2 with send/recv (double buffering).

Both with copy=True and copy=False. Prints one JSON object (medians over --repeats, the
ratio of each repeat's pair, the load average); progress lines go to stderr.

Usage: /usr/bin/python3 scripts/bench/bench_python.py [--build build/release] [--num-envs 64]
       [--seconds 2] [--repeats 5] [--cpu 1] [--server-cpu 0] [--client-cpu 1]
       [--gymnasium ../shared/thirdparty/gymnasium-1.3.0] [--skip-server]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), os.pardir, os.pardir))


def python_rate(envs, table, seconds):
    """env steps per second of envs.step() over `seconds` (clock read every 64 vector steps)."""
    envs.reset()
    n, rows, steps, row = envs.num_envs, len(table), 0, 0
    t0 = time.perf_counter()
    elapsed = 0.0
    while elapsed < seconds:
        for _ in range(64):
            envs.step(table[row])
            row = (row + 1) % rows
        steps += 64 * n
        elapsed = time.perf_counter() - t0
    return steps / elapsed


def python_rate_groups(envs, table, seconds):
    """env steps per second of the group pair, double-buffered: recv a group, send it again."""
    envs.reset()
    rows, steps, row = len(table), 0, 0
    for g, (first, count) in enumerate(envs.groups):
        envs.send(g, table[0][first:first + count])
    t0 = time.perf_counter()
    elapsed = 0.0
    while elapsed < seconds:
        for _ in range(64):
            g = envs.recv()[0]
            first, count = envs.groups[g]
            envs.send(g, table[row][first:first + count])
            steps += count
            row = (row + 1) % rows
        elapsed = time.perf_counter() - t0
    while envs.in_flight:
        envs.recv()
    return steps / elapsed


def cpp(args, bin_dir):
    # args[0] is the benchmark: "env" (navenv-env-bench) or "shm" (navenv-shm-bench).
    out = subprocess.run([os.path.join(bin_dir, f"navenv-{args[0]}-bench"), *args[1:], "--json"], check=True,
                         capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def summary(pairs):
    """Medians of the Python and C++ rates and of the per-repeat ratios."""
    return {"python_steps_per_second": statistics.median(p for p, _ in pairs),
            "cpp_steps_per_second": statistics.median(c for _, c in pairs),
            "ratio": statistics.median(p / c for p, c in pairs),
            "repeat_ratios": [round(p / c, 4) for p, c in pairs],
            "repeat_python_steps_per_second": [round(p) for p, _ in pairs],
            "repeat_cpp_steps_per_second": [round(c) for _, c in pairs]}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"), help="build directory")
    ap.add_argument("--dataset", default=os.path.join(ROOT, "datasets", "safety.json"))
    ap.add_argument("--num-envs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=2.0, help="seconds per measured phase")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=1, help="CPU of the in-process runs (Python and C++)")
    ap.add_argument("--server-cpu", type=int, default=0)
    ap.add_argument("--client-cpu", type=int, default=1)
    ap.add_argument("--skip-server", action="store_true", help="in-process only")
    default_gym = os.path.join(ROOT, os.pardir, "shared", "thirdparty", "gymnasium-1.3.0")
    ap.add_argument("--gymnasium", default=default_gym if os.path.isdir(default_gym) else "",
                    help="a Gymnasium source folder for the wrapper phase ('' to skip it; default %(default)s)")
    a = ap.parse_args()
    sys.path.insert(0, os.path.join(a.build, "python"))
    if a.gymnasium:
        sys.path.insert(0, a.gymnasium)
    import navenv

    bin_dir = os.path.join(a.build, "bin")
    n = a.num_envs
    probe = navenv.make_vec(a.dataset, 1)
    low, high = probe.single_action_space.low, probe.single_action_space.high
    rng = np.random.default_rng(0)
    table = rng.uniform(low, high, size=(1024, n, 2)).astype(np.float32)
    result = {"bench": "python", "num_envs": n, "seconds": a.seconds, "repeats": a.repeats,
              "cpu": a.cpu, "server_cpu": a.server_cpu, "client_cpu": a.client_cpu,
              "load_average_start": os.getloadavg()[0]}

    # In-process: each Python variant alternates with navenv-env-bench on the same CPU.
    # (autoreset mode, copy, wrappers): "" none; "gymnasium" Gymnasium's RecordEpisodeStatistics
    # and ClipAction; "navenv" the same with navenv.wrappers.ClipAction (the batch in one call).
    variants = [("same-step", True, ""), ("same-step", False, ""), ("next-step", True, ""),
                ("next-step", False, "")]
    if navenv.HAVE_GYMNASIUM:
        variants += [("next-step", True, "gymnasium"), ("next-step", True, "navenv")]
        from gymnasium.wrappers import vector as W

        import navenv.wrappers
        result["gymnasium"] = __import__("gymnasium").__version__

    def make(mode, copy, wrapped):
        envs = navenv.make_vec(a.dataset, n, copy=copy, autoreset_mode=mode)
        if not wrapped:
            return envs
        clip = W.ClipAction if wrapped == "gymnasium" else navenv.wrappers.ClipAction
        return clip(W.RecordEpisodeStatistics(envs))

    def wrapper_names(wrapped):
        return {"": [], "gymnasium": ["RecordEpisodeStatistics", "ClipAction"],
                "navenv": ["RecordEpisodeStatistics", "navenv.wrappers.ClipAction"]}[wrapped]

    def label(mode, copy, wrapped):
        return f"{mode}, copy={copy}" + (f", {'+'.join(wrapper_names(wrapped))}" if wrapped else "")

    own = os.sched_getaffinity(0)
    os.sched_setaffinity(0, {a.cpu})
    pairs = {v: [] for v in variants}
    for rep in range(a.repeats):
        for v in variants:
            c = cpp(["env", "--dataset", a.dataset, "--num-envs", str(n), "--seconds", str(a.seconds),
                     "--repeats", "1", "--cpu", str(a.cpu)], bin_dir)["steps_per_second"]
            envs = make(*v)
            p = python_rate(envs, table, a.seconds)
            envs.close()
            pairs[v].append((p, c))
            print(f"in-process repeat {rep + 1}/{a.repeats} {label(*v)}: Python {p:,.0f} steps/s, "
                  f"navenv-env-bench {c:,.0f} (ratio {p / c:.3f}); load {os.getloadavg()[0]:.2f}",
                  file=sys.stderr)
    result["in_process"] = {"cpp": "navenv-env-bench",
                            "variants": [{"autoreset": m, "copy": cp, "wrappers": wrapper_names(w),
                                          **summary(pairs[(m, cp, w)])} for m, cp, w in variants]}

    # Over a server: Python's client against navenv-shm-bench's, same CPUs; one group of n
    # (step()) and two groups of n / 2 (send/recv, double-buffered).
    if not a.skip_server:
        os.sched_setaffinity(0, {a.client_cpu})
        for groups in (1, 2):
            pairs = {True: [], False: []}
            for rep in range(a.repeats):
                for copy in (True, False):
                    c = cpp(["shm", "--dataset", a.dataset, "--group-size", str(n // groups),
                             "--groups", str(groups), "--seconds", str(a.seconds), "--repeats", "1",
                             "--server-cpu", str(a.server_cpu), "--client-cpu", str(a.client_cpu)],
                            bin_dir)["steps_per_second"]
                    with navenv.spawn_server(a.dataset, n // groups * groups, groups=groups, cpu=a.server_cpu,
                                             autoreset_mode="same-step") as srv, srv.connect(copy=copy) as envs:
                        p = (python_rate if groups == 1 else python_rate_groups)(envs, table, a.seconds)
                    pairs[copy].append((p, c))
                    print(f"server G={groups} repeat {rep + 1}/{a.repeats} copy={copy}: Python {p:,.0f} "
                          f"steps/s, navenv-shm-bench served {c:,.0f} (ratio {p / c:.3f}); "
                          f"load {os.getloadavg()[0]:.2f}", file=sys.stderr)
            result[f"server_groups{groups}"] = {
                "copy": summary(pairs[True]), "no_copy": summary(pairs[False]),
                "cpp": "navenv-shm-bench (served steps/s)", "groups": groups,
                "python_call": "step()" if groups == 1 else "send/recv"}
    os.sched_setaffinity(0, own)
    result["load_average_end"] = os.getloadavg()[0]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
