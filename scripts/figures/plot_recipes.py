#!/usr/bin/python3
"""The val success rate of learners against env steps and against training wall time, side by
side: navenv-train's checkpoints (RUN/val_curve.csv of scripts/figures/eval_checkpoints.py) and the
recipes of examples/ (their RUN/curve.csv), for docs/results.md ("Gymnasium and SB3 recipes").
Prints, per run, the first point at or above --target (steps, seconds) as one JSON line.

Usage: scripts/figures/plot_recipes.py [--target 90] [--title T] -o curves.png LABEL=RUN [LABEL=RUN ...]
"""
import argparse
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

# (file in the run folder, its steps, seconds and SR columns)
FORMATS = [("val_curve.csv", "env_steps", "wall_time_s", "success_rate"),
           ("curve.csv", "global_step", "train_seconds", "val_success_rate")]


def load(run):
    for name, steps, secs, sr in FORMATS:
        path = os.path.join(run, name)
        if os.path.isfile(path):
            with open(path, newline="") as f:
                rows = list(csv.DictReader(f))
            if not rows:
                sys.exit(f"plot_recipes.py: {path}: no rows")
            try:
                return [(int(r[steps]), float(r[secs]), float(r[sr])) for r in rows]
            except (KeyError, ValueError) as e:
                sys.exit(f"plot_recipes.py: {path}: bad row ({e})")
    sys.exit(f"plot_recipes.py: {run}: neither val_curve.csv nor curve.csv")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", nargs="+", help="LABEL=RUN")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--target", type=float, default=90.0, help="SR (%%) whose first crossing is reported")
    ap.add_argument("--title", default="val success rate (deterministic policy), safety map")
    a = ap.parse_args()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.2))
    for spec in a.runs:
        label, _, run = spec.partition("=")
        if not run:
            label, run = os.path.basename(os.path.normpath(spec)), spec
        pts = load(run)
        axes[0].plot([p[0] / 1e6 for p in pts], [p[2] for p in pts], label=label)
        axes[1].plot([p[1] / 60 for p in pts], [p[2] for p in pts], label=label)
        first = next((p for p in pts if p[2] >= a.target), None)
        print(json.dumps({"run": label, "target": a.target, "first_steps": first and first[0],
                          "first_seconds": first and first[1], "first_sr": first and first[2],
                          "last_steps": pts[-1][0], "last_seconds": pts[-1][1], "last_sr": pts[-1][2],
                          "best_sr": max(p[2] for p in pts)}))
    for ax, xl in zip(axes, ("env steps (M)", "training wall time (min)")):
        ax.axhline(a.target, color="grey", lw=0.8, ls=":")
        ax.set_xlabel(xl)
        ax.set_ylabel("val SR (%)")
        ax.set_ylim(0, 101)
        ax.grid(alpha=0.3)
    axes[1].legend(loc="lower right", fontsize=8)
    fig.suptitle(a.title)
    fig.tight_layout()
    fig.savefig(a.output, dpi=110)


if __name__ == "__main__":
    main()
