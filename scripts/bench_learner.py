#!/usr/bin/python3
"""Learner benchmarks for docs/performance.md ("## Learner"), one JSON object on stdout.

1. navenv-agent-bench: update throughput (samples/s per epoch) and action inference per step.
2. End-to-end training steps/s, the envs in navenv-server (its own process, group double
   buffering) versus everything sequential in this process (--in-process), in the same run:
   the two modes alternate, REPEATS times each, and the medians and their ratio are reported.

Usage: scripts/bench_learner.py [--build DIR] [--config agent/configs/ppo.json]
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


def tool(build, name):
    """A program of the build: build/bin (the top-level layout) or its subdirectory."""
    for d in ("bin", "agent", "env", "protocol", ""):
        path = os.path.join(build, d, name)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    sys.exit(f"{os.path.basename(sys.argv[0])}: {name} not found under {build} (build it first)")


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"bench_learner.py: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    return p.stdout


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

    bench = json.loads(run([tool(a.build, "navenv-agent-bench"), "--config", a.config]))
    modes = {"in_process": "--in-process", "server": "--spawn-server"}
    results = {k: [] for k in modes}
    with tempfile.TemporaryDirectory(prefix="navenv-bench-learner-") as tmp:
        for r in range(a.repeats):
            for k, flag in modes.items():
                results[k].append(train_steps_per_s(a.build, flag, a.config, a.dataset, a.steps,
                                                    os.path.join(tmp, f"{k}-{r}")))
    e2e = {}
    for k, rs in results.items():
        e2e[k] = {
            "steps_per_s_median": statistics.median(x["steps_per_s"] for x in rs),
            "rollout_steps_per_s_median": statistics.median(x["rollout_steps_per_s"] for x in rs),
            "runs": [round(x["steps_per_s"], 1) for x in rs],
        }
    # Paired ratios (server / in-process of the same repeat) are less exposed to load that changes
    # during the benchmark than a ratio of medians.
    pair = lambda key: statistics.median(s[key] / i[key] for s, i in zip(results["server"], results["in_process"]))
    out = {
        "benchmark": "scripts/bench_learner.py",
        "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
                    "load_avg_at_end": os.getloadavg()},
        "config": a.config,
        "dataset": a.dataset,
        "steps_per_run": a.steps,
        "repeats": a.repeats,
        "agent_bench": bench,
        "end_to_end": e2e,
        "server_over_in_process": e2e["server"]["steps_per_s_median"] / e2e["in_process"]["steps_per_s_median"],
        "server_over_in_process_paired_median": pair("steps_per_s"),
        "rollout_server_over_in_process_paired_median": pair("rollout_steps_per_s"),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
