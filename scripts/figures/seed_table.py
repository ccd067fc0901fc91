#!/usr/bin/python3
"""One row per training run: a policy of the run on a split (navenv-eval, deterministic) and what the
run's files say about training: mean episode cost over all iterations and the last 20, the collision
rate of all training episodes, the training success rate of the last 20 iterations, the run's wall
time, and, when RUN/val_curve.csv (or --curve) exists (scripts/figures/eval_checkpoints.py), the first
checkpoint whose policy reached --target % SR on the curve's split.

--pick final (default) evaluates RUN/policy.json; --pick best the checkpoint with the highest SR in
the curve (the earliest of equals), which is how a tuning split picks a policy: evaluate the
checkpoints on it (eval_checkpoints.py --curve tune_curve.csv), then report --dataset/--split once.
--minutes T restricts the pick to the checkpoints written in the run's first T minutes, so runs of
different lengths are compared at one wall-time budget.

Usage: scripts/figures/seed_table.py [--build DIR] [--dataset datasets/safety.json] [--split val]
                             [--target 90] [--curve val_curve.csv] [--pick final|best] [--minutes T]
                             [--json]
                             LABEL=RUN [LABEL=RUN ...]
"""
import argparse
import csv
import json
import os
import statistics
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))  # scripts/navenv_tools.py
from navenv_tools import curve_split, evaluate, tool  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def row(build, label, run, dataset, split, target, curve_name, pick, minutes):
    metrics = read_csv(os.path.join(run, "metrics.csv"))
    if not metrics:
        sys.exit(f"seed_table.py: {run}/metrics.csv has no iterations")
    last = metrics[-20:]
    curve_path = os.path.join(run, curve_name)
    curve = read_csv(curve_path) if os.path.exists(curve_path) else None
    policy, picked = os.path.join(run, "policy.json"), None
    if pick == "best":
        if not curve:
            sys.exit(f"seed_table.py: --pick best: {curve_path} is missing or empty (eval_checkpoints.py)")
        within = [c for c in curve
                  if minutes is None or (c["wall_time_s"] and float(c["wall_time_s"]) <= 60 * minutes)]
        if not within:
            sys.exit(f"seed_table.py: {curve_path}: no checkpoint within the first {minutes:g} minutes")
        best = max(within, key=lambda c: (float(c["success_rate"]), -int(c["iteration"])))
        picked = {"iteration": int(best["iteration"]), "env_steps": int(best["env_steps"]),
                  "wall_time_s": float(best["wall_time_s"]) if best["wall_time_s"] else None,
                  "curve_success_rate": float(best["success_rate"])}
        policy = os.path.join(run, "checkpoints", f"iter_{picked['iteration']:06d}.json")
    r = evaluate(build, policy, dataset, split)
    episodes = sum(int(m["episodes"]) for m in metrics)
    out = {
        "label": label, "run": run, "policy": policy, "picked": picked,
        "env_steps": int(metrics[-1]["env_steps"]),
        "wall_time_s": float(metrics[-1]["wall_time_s"]),
        "success_rate": r["success_rate"], "collision_rate": r["collision_rate"],
        "timeout_rate": r["timeout_rate"], "mmc": r["mmc"], "mean_episode_cost": r["mean_episode_cost"],
        "train_cost_all": statistics.mean(float(m["mean_episode_cost"]) for m in metrics),
        "train_cost_last20": statistics.mean(float(m["mean_episode_cost"]) for m in last),
        "train_success_last20": statistics.mean(float(m["success_rate"]) for m in last),
        # each iteration's rate is over its finished episodes: weight by them (none: no rate, nan)
        "train_collision_all": sum(float(m["collision_rate"]) * int(m["episodes"])
                                   for m in metrics if int(m["episodes"]) > 0) / max(episodes, 1),
        "first_target": None,
    }
    if curve:
        for c in curve:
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
    ap.add_argument("--curve", default="val_curve.csv", help="checkpoint curve file in each RUN")
    ap.add_argument("--pick", choices=["final", "best"], default="final",
                    help="final: RUN/policy.json; best: the curve's best checkpoint")
    ap.add_argument("--minutes", type=float, default=None,
                    help="with --pick best: only checkpoints of the run's first T minutes")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON instead of markdown")
    a = ap.parse_args()
    if a.minutes is not None and (a.pick != "best" or a.minutes <= 0):
        sys.exit("seed_table.py: --minutes needs --pick best and a positive number")
    tool(a.build, "navenv-eval")  # fail early when it is not built
    rows = []
    for spec in a.runs:
        if "=" not in spec:
            sys.exit(f"seed_table.py: {spec}: expected LABEL=RUN")
        label, run = spec.split("=", 1)
        rows.append(row(a.build, label, run, a.dataset, a.split, a.target, a.curve, a.pick, a.minutes))
    if a.json:
        print(json.dumps(rows, indent=1))
        return
    on = curve_split(a.curve)
    which = "final policy" if a.pick == "final" else f"best checkpoint on {on}"
    if a.minutes is not None:
        which += f" within the first {a.minutes:g} min"
    print(f"{a.dataset}, split {a.split}, {which} of each run (deterministic)\n")
    picked_col = " picked |" if a.pick == "best" else ""
    print(f"| run | env steps | wall time |{picked_col} SR % | CR % | MMC m | {a.split} cost | "
          f"train cost (all / last 20) | train CR all % | train SR last 20 % | "
          f"first >= {a.target:g} % SR on {on} |")
    print("|---|---|---|" + ("---|" if a.pick == "best" else "") + "---|---|---|---|---|---|---|---|")
    for r in rows:
        mmc = "-" if r["mmc"] is None else f"{r['mmc']:.3f}"
        ft = r["first_target"]
        if ft is None:
            first = "never" if os.path.exists(os.path.join(r["run"], a.curve)) else "-"
        else:
            wall = "" if ft["wall_time_s"] is None else f", {ft['wall_time_s']:.0f} s"
            first = f"iter {ft['iteration']} ({ft['env_steps'] / 1e6:.2f} M steps{wall})"
        pk = r["picked"]
        picked = ""
        if pk is not None:
            wall = "" if pk["wall_time_s"] is None else f", {pk['wall_time_s'] / 60:.1f} min"
            picked = (f" iter {pk['iteration']} ({pk['env_steps'] / 1e6:.1f} M{wall}; "
                      f"{pk['curve_success_rate']:.1f} %) |")
        print(f"| {r['label']} | {r['env_steps'] / 1e6:.1f} M | {r['wall_time_s'] / 60:.1f} min |{picked} "
              f"{r['success_rate']:.2f} | {r['collision_rate']:.2f} | {mmc} | {r['mean_episode_cost']:.2f} | "
              f"{r['train_cost_all']:.1f} / {r['train_cost_last20']:.1f} | {r['train_collision_all']:.1f} | "
              f"{r['train_success_last20']:.1f} | {first} |")


if __name__ == "__main__":
    main()
