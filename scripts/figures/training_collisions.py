#!/usr/bin/python3
"""The paper's second claim, "makes less collisions while training", read off navenv-train runs:
per run, the collision rate of the training episodes over the whole run, over its first --early
env steps and over its last --last iterations, the multiplier's first iteration above 0 and the mean
episode cost; then one mean row per group (the label up to its last "-s", so PPO-s1, PPO-s2 and
PPO-s3 make the group PPO).

Each iteration's collision_rate in metrics.csv is over the episodes that ended in it, so the rates
are weighted by those episodes (an iteration in which none ended adds nothing). Only the runs'
metrics.csv files are read; nothing is evaluated.

Usage: scripts/figures/training_collisions.py [--early 2000000] [--last 200] [--json] LABEL=RUN [LABEL=RUN ...]
"""
import argparse
import csv
import json
import os
import statistics
import sys


def read_metrics(run):
    path = os.path.join(run, "metrics.csv")
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"training_collisions.py: {path}: {e.strerror}")
    need = {"iteration", "env_steps", "episodes", "collision_rate", "mean_episode_cost", "lambda"}
    if not rows or not need <= set(rows[0]):
        sys.exit(f"training_collisions.py: {path}: no iterations, or not navenv-train's columns "
                 f"(needs {', '.join(sorted(need))})")
    return rows


def rate(rows):
    """Collisions over the episodes that ended in rows, in %; None when none ended."""
    episodes = sum(int(m["episodes"]) for m in rows)
    if episodes == 0:
        return None
    return sum(float(m["collision_rate"]) * int(m["episodes"]) for m in rows if int(m["episodes"]) > 0) / episodes


def summarise(label, run, early, last):
    m = read_metrics(run)
    lam = next((int(r["iteration"]) for r in m if float(r["lambda"]) > 0), None)
    return {"label": label, "run": run, "env_steps": int(m[-1]["env_steps"]), "iterations": len(m),
            "episodes": sum(int(r["episodes"]) for r in m),
            "cr_all": rate(m), "cr_early": rate([r for r in m if int(r["env_steps"]) <= early]),
            "cr_last": rate(m[-last:]), "lambda_first_iteration": lam,
            "train_cost_all": statistics.mean(float(r["mean_episode_cost"]) for r in m)}


def group_of(label):
    head, sep, tail = label.rpartition("-s")
    return head if sep and tail.isdigit() else label


def fmt(x, digits=2):
    return "-" if x is None else f"{x:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="LABEL=RUN directory of navenv-train")
    ap.add_argument("--early", type=int, default=2_000_000, help="env steps of the early window")
    ap.add_argument("--last", type=int, default=200, help="iterations of the late window")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON instead of markdown")
    a = ap.parse_args()
    if a.early <= 0 or a.last <= 0:
        sys.exit("training_collisions.py: --early and --last must be positive")
    rows = []
    for spec in a.runs:
        label, sep, run = spec.partition("=")
        if not sep or not label or not run:
            sys.exit(f"training_collisions.py: {spec}: expected LABEL=RUN")
        rows.append(summarise(label, run, a.early, a.last))
    groups = {}
    for r in rows:
        groups.setdefault(group_of(r["label"]), []).append(r)
    means = []
    for g, rs in groups.items():
        if len(rs) < 2:
            continue
        mean = {"label": f"{g} mean", "runs": len(rs)}
        for k in ("cr_all", "cr_early", "cr_last", "train_cost_all"):
            vals = [r[k] for r in rs if r[k] is not None]
            mean[k] = statistics.mean(vals) if vals else None
        means.append(mean)
    if a.json:
        print(json.dumps({"rows": rows, "means": means}, indent=1))
        return
    early = f"{a.early / 1e6:g} M"
    print(f"| run | env steps | training episodes | train CR % (whole run / first {early} steps / "
          f"last {a.last} iterations) | lambda > 0 from iteration | train cost (mean per iteration) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        lam = "never" if r["lambda_first_iteration"] is None else str(r["lambda_first_iteration"])
        print(f"| {r['label']} | {r['env_steps'] / 1e6:.1f} M | {r['episodes']} | {fmt(r['cr_all'])} / "
              f"{fmt(r['cr_early'])} / {fmt(r['cr_last'])} | {lam} | {fmt(r['train_cost_all'], 1)} |")
    for m in means:
        print(f"| {m['label']} ({m['runs']} runs) | | | {fmt(m['cr_all'])} / {fmt(m['cr_early'])} / "
              f"{fmt(m['cr_last'])} | | {fmt(m['train_cost_all'], 1)} |")


if __name__ == "__main__":
    main()
