#!/usr/bin/python3
"""Steps per second of the reference POLAMP env in Python, the figure docs/performance.md sets
navenv-env-bench beside: random actions uniform in the action box, as navenv-env-bench draws
them, on the tasks of --task-dir's train_map0.txt in turn (a new task at every episode end, resets
included in the time), one process, for --seconds after one warm-up episode. Prints one JSON line.

Mode lib: POLAMPEnvironment (SPEIS polamp_env/lib); wrapper: the study's GCPOLAMPEnvironment on
top of it (bark_ml_ris). The reference files come from --ref, as for compare.py (README.md).

Usage: bench_reference.py --ref DIR [--mode lib|wrapper] [--seconds 20] [--repeats 3] [--cpu N]
"""
import argparse
import contextlib
import copy
import io
import json
import os
import statistics
import sys
import time

import numpy as np

sys.dont_write_bytecode = True
import common  # noqa: E402
from compare import reference_config  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    common.add_path_args(ap)
    ap.add_argument("--mode", choices=["lib", "wrapper"], default="lib")
    ap.add_argument("--seconds", type=float, default=20.0, help="measuring time per repeat")
    ap.add_argument("--repeats", type=int, default=3, help="repeats (the median is reported)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the actions")
    ap.add_argument("--cpu", type=int, default=None, help="pin to this CPU")
    a = ap.parse_args()
    if a.seconds <= 0 or a.repeats < 1:
        ap.error("--seconds must be positive and --repeats at least 1")
    wrapper = a.mode == "wrapper"
    common.check_ref(ap, a.ref, wrapper)
    common.check_dir(ap, "--task-dir", a.task_dir, ["obstacle_map0.txt", "train_map0.txt"])
    if a.cpu is not None:
        os.sched_setaffinity(0, {a.cpu})
    common.import_reference(a.ref, wrapper)
    cfg = reference_config(a.ref, a.task_dir, wrapper, 0.0, True)
    n_tasks = len(cfg["tasks"]["map0"])
    quiet = io.StringIO()    # the reference prints on every reset
    if wrapper:
        from envs.goal_polamp_env.env import GCPOLAMPEnvironment as Env
    else:
        from polamp_env.lib.envs import POLAMPEnvironment as Env
    env = Env("polamp_env", copy.deepcopy(cfg))
    car = cfg["vehicle_config"]
    # the wrapper takes the action over its bounds, the lib in physical units (max_ang_vel in degrees)
    scale = np.array([1.0, 1.0]) if wrapper else np.array([car["max_acc"], np.radians(car["max_ang_vel"])])
    rng = np.random.RandomState(a.seed)
    task = 0

    def episode_steps(limit_time):
        """Steps of whole episodes until limit_time (perf_counter) has passed."""
        nonlocal task
        steps = 0
        while True:
            with contextlib.redirect_stdout(quiet):
                env.reset(id=task, val_key="map0")
            task = (task + 1) % n_tasks
            done = False
            while not done:
                u = (rng.random_sample(2) * 2.0 - 1.0) * scale
                _, _, done, _ = env.step([float(u[0]), float(u[1])])
                steps += 1
            quiet.seek(0)
            quiet.truncate()
            if time.perf_counter() >= limit_time:
                return steps

    episode_steps(time.perf_counter())   # warm-up: one episode
    rates = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        n = episode_steps(t0 + a.seconds)
        rates.append(n / (time.perf_counter() - t0))
    print(json.dumps({"bench": "polamp_reference", "mode": a.mode, "tasks": n_tasks, "seconds": a.seconds,
                      "repeats": a.repeats, "repeat_steps_per_second": rates,
                      "steps_per_second": statistics.median(rates), "cpu": a.cpu}))


if __name__ == "__main__":
    main()
