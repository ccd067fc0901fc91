#!/usr/bin/python3
"""Learner benchmarks, one JSON object on stdout (its figures, of the learner before the run-time
kernels: docs/notes/2026-12-learner-before-runtime-kernels.md).

1. navenv-agent-bench: update throughput (samples/s per epoch) with update_threads 1 and 2, and
   action inference per step.
2. End-to-end training steps/s in the same run, the modes alternating, REPEATS times each:
   - in_process: everything sequential in one process (--in-process, update_threads 1);
   - server_1thread: the envs in navenv-server (its own process, group double buffering), the
     update on one thread;
   - server: the same with the critics on a second update thread (update_threads 2, the default).
   Medians and paired ratios against in_process are reported.

Usage: scripts/bench/bench_learner.py [--build DIR] [--config agent/configs/ppo.json]
                                        [--dataset datasets/safety.json] [--steps N] [--repeats R]
"""
import argparse
import csv
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))  # scripts/navenv_tools.py
from navenv_tools import tool  # noqa: E402


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"bench_learner.py: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    return p.stdout


def with_threads(config, threads, tmp):
    """A copy of the config with update_threads set."""
    with open(config) as f:
        c = json.load(f)
    c["update_threads"] = threads
    path = os.path.join(tmp, f"config-threads{threads}.json")
    with open(path, "w") as f:
        json.dump(c, f)
    return path


def train_steps_per_s(build, mode, config, dataset, steps, out):
    run([tool(build, "navenv-train"), "--config", config, mode, "--dataset", dataset,
         "--out", out, "--steps", str(steps), "--quiet"])
    with open(os.path.join(out, "metrics.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    # Skip the first iteration (start-up, cold caches); per iteration = rollout + update.
    rows = rows[1:] if len(rows) > 1 else rows
    return {
        "steps_per_s": statistics.median(float(r["steps_per_s"]) for r in rows),
        "rollout_steps_per_s": statistics.median(float(r["rollout_steps_per_s"]) for r in rows),
        "iterations": len(rows),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build/release")
    ap.add_argument("--config", default="agent/configs/ppo.json")
    ap.add_argument("--dataset", default="datasets/safety.json")
    ap.add_argument("--steps", type=int, default=200000, help="env steps per training run")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()

    modes = {"in_process": ("--in-process", 1), "server_1thread": ("--spawn-server", 1),
             "server": ("--spawn-server", 2)}
    results = {k: [] for k in modes}
    with tempfile.TemporaryDirectory(prefix="navenv-bench-learner-") as tmp:
        configs = {t: with_threads(a.config, t, tmp) for t in (1, 2)}
        bench = {f"update_threads_{t}": json.loads(run([tool(a.build, "navenv-agent-bench"), "--config", configs[t]]))
                 for t in (1, 2)}
        for r in range(a.repeats):
            for k, (flag, threads) in modes.items():
                results[k].append(train_steps_per_s(a.build, flag, configs[threads], a.dataset, a.steps,
                                                    os.path.join(tmp, f"{k}-{r}")))
    e2e = {}
    for k, rs in results.items():
        e2e[k] = {
            "steps_per_s_median": statistics.median(x["steps_per_s"] for x in rs),
            "rollout_steps_per_s_median": statistics.median(x["rollout_steps_per_s"] for x in rs),
            "runs": [round(x["steps_per_s"], 1) for x in rs],
        }
    # Paired ratios (a mode / in-process of the same repeat) are less exposed to load that changes
    # during the benchmark than a ratio of medians.
    pair = lambda mode, key: statistics.median(s[key] / i[key] for s, i in zip(results[mode], results["in_process"]))
    u1 = bench["update_threads_1"]["update_samples_per_s_median"]
    u2 = bench["update_threads_2"]["update_samples_per_s_median"]
    out = {
        "benchmark": "scripts/bench/bench_learner.py",
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
                    "load_avg_at_end": os.getloadavg()},
        "config": a.config,
        "dataset": a.dataset,
        "steps_per_run": a.steps,
        "repeats": a.repeats,
        "agent_bench": bench,
        "end_to_end": e2e,
        "update_two_threads_over_one": u2 / u1,
        "server_over_in_process": e2e["server"]["steps_per_s_median"] / e2e["in_process"]["steps_per_s_median"],
        "server_over_in_process_paired_median": pair("server", "steps_per_s"),
        "server_1thread_over_in_process_paired_median": pair("server_1thread", "steps_per_s"),
        "rollout_server_over_in_process_paired_median": pair("server", "rollout_steps_per_s"),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
