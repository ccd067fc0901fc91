#!/usr/bin/python3
"""One row per training run: the final policy on a split (navenv-eval, deterministic) and what the
run's files say about training: mean episode cost over all iterations and the last 20, the training
success rate of the last 20 iterations, the run's wall time, and, when RUN/val_curve.csv exists
(scripts/eval_checkpoints.py), the first checkpoint whose policy reached --target % SR on the split.

Usage: scripts/seed_table.py [--build DIR] [--dataset datasets/safety.json] [--split val]
                             [--target 90] [--json] LABEL=RUN [LABEL=RUN ...]
"""
import argparse
import csv
import json
import os
import statistics
import sys

from navenv_tools import evaluate, tool


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def row(build, label, run, dataset, split, target):
    metrics = read_csv(os.path.join(run, "metrics.csv"))
    if not metrics:
        sys.exit(f"seed_table.py: {run}/metrics.csv has no iterations")
    last = metrics[-20:]
    r = evaluate(build, os.path.join(run, "policy.json"), dataset, split)
    out = {
        "label": label, "run": run, "env_steps": int(metrics[-1]["env_steps"]),
        "wall_time_s": float(metrics[-1]["wall_time_s"]),
        "success_rate": r["success_rate"], "collision_rate": r["collision_rate"],
        "timeout_rate": r["timeout_rate"], "mmc": r["mmc"], "mean_episode_cost": r["mean_episode_cost"],
        "train_cost_all": statistics.mean(float(m["mean_episode_cost"]) for m in metrics),
        "train_cost_last20": statistics.mean(float(m["mean_episode_cost"]) for m in last),
        "train_success_last20": statistics.mean(float(m["success_rate"]) for m in last),
        "first_target": None,
    }
    curve = os.path.join(run, "val_curve.csv")
    if os.path.exists(curve):
        for c in read_csv(curve):
            if float(c["success_rate"]) >= target:
                out["first_target"] = {"iteration": int(c["iteration"]), "env_steps": int(c["env_steps"]),
                                       "wall_time_s": float(c["wall_time_s"]) if c["wall_time_s"] else None,
                                       "success_rate": float(c["success_rate"])}
                break
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="LABEL=RUN directory of navenv-train")
    ap.add_argument("--build", default="build/release")
    ap.add_argument("--dataset", default="datasets/safety.json")
    ap.add_argument("--split", default="val")
    ap.add_argument("--target", type=float, default=90.0, help="SR %% for the first-reached column")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON instead of markdown")
    a = ap.parse_args()
    tool(a.build, "navenv-eval")  # fail early when it is not built
    rows = []
    for spec in a.runs:
        if "=" not in spec:
            sys.exit(f"seed_table.py: {spec}: expected LABEL=RUN")
        label, run = spec.split("=", 1)
        rows.append(row(a.build, label, run, a.dataset, a.split, a.target))
    if a.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{a.dataset}, split {a.split}, final policy of each run (deterministic)\n")
    print(f"| run | env steps | wall time | SR % | CR % | MMC m | val cost | train cost (all / last 20) | "
          f"train SR last 20 % | first >= {a.target:g} % SR on {a.split} |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        mmc = "-" if r["mmc"] is None else f"{r['mmc']:.3f}"
        ft = r["first_target"]
        if ft is None:
            first = "never" if os.path.exists(os.path.join(r["run"], "val_curve.csv")) else "-"
        else:
            wall = "" if ft["wall_time_s"] is None else f", {ft['wall_time_s']:.0f} s"
            first = f"iter {ft['iteration']} ({ft['env_steps'] / 1e6:.2f} M steps{wall})"
        print(f"| {r['label']} | {r['env_steps'] / 1e6:.1f} M | {r['wall_time_s'] / 60:.1f} min | "
              f"{r['success_rate']:.2f} | {r['collision_rate']:.2f} | {mmc} | {r['mean_episode_cost']:.2f} | "
              f"{r['train_cost_all']:.1f} / {r['train_cost_last20']:.1f} | {r['train_success_last20']:.1f} | {first} |")


if __name__ == "__main__":
    main()
