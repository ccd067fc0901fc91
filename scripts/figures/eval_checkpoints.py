#!/usr/bin/python3
"""Evaluates every checkpoint of a navenv-train run on a split (navenv-eval, deterministic) and
writes RUN/val_curve.csv (or --curve NAME): iteration, env_steps, wall_time_s, success/collision/timeout
rate, MMC, mean episode cost. plot_training.py draws it beside the training success rate; seed_table.py
--pick best picks a run's checkpoint from it. Tuning on a split of its own (polamp12): --dataset that
split, --curve tune_curve.csv.

Usage: scripts/figures/eval_checkpoints.py [--build DIR] [--dataset datasets/safety.json] [--split val]
                                   [--curve val_curve.csv] [--every N] RUN [RUN ...]
"""
import argparse
import csv
import glob
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))  # scripts/navenv_tools.py
from navenv_tools import evaluate, tool  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--build", default="build/release")
    ap.add_argument("--dataset", default="datasets/safety.json")
    ap.add_argument("--split", default="val")
    ap.add_argument("--curve", default="val_curve.csv", help="file name written in each RUN")
    ap.add_argument("--every", type=int, default=1, help="evaluate every N-th checkpoint only")
    a = ap.parse_args()
    if a.every < 1 or os.path.basename(a.curve) != a.curve:
        sys.exit("eval_checkpoints.py: --every must be >= 1 and --curve a file name (no directory)")
    tool(a.build, "navenv-eval")  # fail early when it is not built
    for run in a.runs:
        with open(os.path.join(run, "metrics.csv"), newline="") as f:
            wall = {int(r["iteration"]): float(r["wall_time_s"]) for r in csv.DictReader(f)}
        rows = []
        for ck in sorted(glob.glob(os.path.join(run, "checkpoints", "iter_*.json")))[a.every - 1::a.every]:
            r = evaluate(a.build, ck, a.dataset, a.split)
            it = int(os.path.basename(ck)[5:-5])
            rows.append([it, r["trained_steps"], wall.get(it, ""), r["success_rate"], r["collision_rate"],
                         r["timeout_rate"], "" if r["mmc"] is None else r["mmc"], r["mean_episode_cost"]])
        out = os.path.join(run, a.curve)
        with open(out + ".tmp", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["iteration", "env_steps", "wall_time_s", "success_rate", "collision_rate", "timeout_rate",
                        "mmc", "mean_episode_cost"])
            w.writerows(rows)
        os.replace(out + ".tmp", out)
        print(f"wrote {out} ({len(rows)} checkpoints)")


if __name__ == "__main__":
    main()
