#!/usr/bin/python3
"""Learning curves of navenv-train runs side by side (like Fig. 2 of the paper).

Usage: scripts/figures/plot_training.py [--smooth K] [--title T] [--curve val_curve.csv] -o curves.png RUN [RUN ...]
A RUN is a run directory (runs/X, with metrics.csv) or a metrics.csv file, optionally as
LABEL=PATH. Plots mean episode return, mean episode cost, success and collision rate (% of the
episodes that ended in each iteration) against env steps, and, dashed, the deterministic
evaluation of the checkpoints from RUN/val_curve.csv (or --curve, e.g. tune_curve.csv; written by
scripts/figures/eval_checkpoints.py), labelled with the curve's split.
"""
import argparse
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))  # scripts/navenv_tools.py
from navenv_tools import curve_split  # noqa: E402

PANELS = [
    ("mean_return", "mean episode return"),
    ("mean_episode_cost", "mean episode cost"),
    ("success_rate", "success rate (%)"),
    ("collision_rate", "collision rate (%)"),
]


def load(path):
    csv_path = os.path.join(path, "metrics.csv") if os.path.isdir(path) else path
    if not os.path.isfile(csv_path):
        sys.exit(f"plot_training.py: {csv_path}: no such metrics file")
    with open(csv_path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"plot_training.py: {csv_path}: no iterations yet")
    need = ["env_steps"] + [k for k, _ in PANELS]
    missing = [k for k in need if k not in rows[0]]
    if missing:
        sys.exit(f"plot_training.py: {csv_path}: missing columns {', '.join(missing)}")

    def col(k):
        out = []
        for r in rows:
            try:
                out.append(float(r[k]))
            except ValueError:
                out.append(math.nan)
        return np.array(out)

    return {k: col(k) for k in need}


def smooth(y, k):
    if k <= 1 or len(y) < 2:
        return y
    out = np.empty_like(y)
    for i in range(len(y)):
        w = y[max(0, i - k + 1): i + 1]
        w = w[~np.isnan(w)]
        out[i] = w.mean() if len(w) else math.nan
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("runs", nargs="+", help="run directory or metrics.csv, optionally LABEL=PATH")
    ap.add_argument("-o", "--output", required=True, help="PNG file to write")
    ap.add_argument("--smooth", type=int, default=5, help="moving-average window in iterations (default 5)")
    ap.add_argument("--title", default="", help="figure title")
    ap.add_argument("--curve", default="val_curve.csv", help="checkpoint curve file in each RUN")
    a = ap.parse_args()
    split = curve_split(a.curve)

    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.6))
    for spec in a.runs:
        label, path = spec.split("=", 1) if "=" in spec and not os.path.exists(spec) else (None, spec)
        label = label or os.path.basename(os.path.normpath(path if os.path.isdir(path) else os.path.dirname(path)))
        d = load(path)
        x = d["env_steps"] / 1e6
        lines = {}
        for ax, (k, name) in zip(axes, PANELS):
            lines[k] = ax.plot(x, smooth(d[k], a.smooth), label=label, linewidth=1.4)[0]
            ax.set_title(name, fontsize=10)
            ax.set_xlabel("env steps (millions)")
            ax.grid(alpha=0.3)
        # Deterministic evaluation of the checkpoints (scripts/figures/eval_checkpoints.py), if present.
        vc = os.path.join(path, a.curve) if os.path.isdir(path) else ""
        if vc and os.path.isfile(vc):
            with open(vc, newline="") as f:
                v = list(csv.DictReader(f))
            vx = np.array([float(r["env_steps"]) for r in v]) / 1e6
            for k in ("success_rate", "collision_rate"):
                ax = axes[[p[0] for p in PANELS].index(k)]
                ax.plot(vx, [float(r[k]) for r in v], linestyle="--", marker=".", markersize=3,
                        color=lines[k].get_color(), linewidth=1.0, label=f"{label} ({split}, deterministic)")
    axes[0].legend(fontsize=9)
    axes[2].legend(fontsize=7, loc="lower right")
    for ax in axes[2:]:
        ax.set_ylim(-2, 102)
    if a.title:
        fig.suptitle(a.title)
    fig.tight_layout()
    tmp = a.output + ".tmp.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, a.output)
    print(f"wrote {a.output} ({len(a.runs)} runs)")


if __name__ == "__main__":
    main()
