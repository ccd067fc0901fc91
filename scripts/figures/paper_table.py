#!/usr/bin/python3
"""The paper's comparison table: evaluates policies with navenv-eval (deterministic, every task of
the split once) and prints SR / CR / MMC / mean episode cost beside the paper's figures.

Usage: scripts/figures/paper_table.py [--build DIR] [--dataset datasets/safety.json] [--split val]
                              [--reference-metrics] PPO=agent/policies/ppo-safety.json LPPO=...
Labels PPO and LPPO get the paper's row (TAROS 2023, validation set); other labels print alone.
--reference-metrics adds the distance figures of the reference's validation (polamp_env
tests/validation.py), from every step of every episode: the mean over the tasks of the mean
min_clearance of the episode's steps ("avg min distance"; min_beam under env/configs/polamp.json),
the smallest episode minimum ("min avg min distance"), and, where the env config uses the
reference's beam collision test, the share of episodes with an exact contact.
"""
import argparse
import glob
import json
import os
import statistics
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))  # scripts/navenv_tools.py
from navenv_tools import evaluate, tool  # noqa: E402

PAPER = {"PPO": (96.25, 3.75, 0.61), "LPPO": (94.5, 3.5, 0.67)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("policies", nargs="+", help="LABEL=policy file")
    ap.add_argument("--build", default="build/release")
    ap.add_argument("--dataset", default="datasets/safety.json")
    ap.add_argument("--split", default="val")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON instead of markdown")
    ap.add_argument("--reference-metrics", action="store_true",
                    help="add tests/validation.py's distance figures and the exact-contact rate")
    ap.add_argument("--moving", action="store_true",
                    help="add the collisions with moving obstacles and the MMC to them")
    a = ap.parse_args()
    tool(a.build, "navenv-eval")  # fail early when it is not built
    rows = []
    for spec in a.policies:
        if "=" not in spec:
            sys.exit(f"paper_table.py: {spec}: expected LABEL=POLICY")
        label, path = spec.split("=", 1)
        if a.reference_metrics:
            with tempfile.TemporaryDirectory() as traj:
                r = evaluate(a.build, path, a.dataset, a.split, trajectories=traj)
                r.update(reference_distances(traj))
        else:
            r = evaluate(a.build, path, a.dataset, a.split)
        r["label"] = label
        rows.append(r)
    keys = ["label", "policy", "tasks", "success_rate", "collision_rate", "timeout_rate", "mmc", "mean_episode_cost"]
    if a.reference_metrics:
        keys += ["avg_min_distance", "min_min_distance", "contact_rate"]
    if a.moving:
        keys += ["moving_collision_rate", "static_collision_rate", "mmc_moving"]
    if a.json:
        print(json.dumps([{k: r.get(k) for k in keys} for r in rows], indent=1))
        return
    if a.moving:
        for r in rows:
            if "moving_collision_rate" not in r:
                sys.exit(f"paper_table.py: {a.dataset} has no moving obstacles (--moving)")
        print(f"{a.dataset}, split {a.split} ({rows[0]['tasks']} tasks), deterministic policy\n")
        print("| policy | SR % | CR % | with moving % | with the map's % | timeout % | MMC m | MMC to moving m | "
              "mean episode cost |")
        print("|---|---|---|---|---|---|---|---|---|")
        fmt = lambda x: "-" if x is None else f"{x:.3f}"  # noqa: E731
        for r in rows:
            print(f"| {r['label']} | {r['success_rate']:.2f} | {r['collision_rate']:.2f} | "
                  f"{r['moving_collision_rate']:.2f} | {r['static_collision_rate']:.2f} | {r['timeout_rate']:.2f} | "
                  f"{fmt(r['mmc'])} | {fmt(r['mmc_moving'])} | {r['mean_episode_cost']:.2f} |")
        return
    if a.reference_metrics:
        print(f"{a.dataset}, split {a.split} ({rows[0]['tasks']} tasks), deterministic policy\n")
        print("| policy | SR % | CR % | timeout % | MMC m | avg min distance m | min min distance m | "
              "exact contact % | mean episode cost | paper SR % | paper CR % | paper MMC m |")
        print("|---|---|---|---|---|---|---|---|---|---|---|---|")
        for r in rows:
            ps = PAPER.get(r["label"])
            paper = " | ".join(f"{x}" for x in ps) if ps else "- | - | -"
            contact = "-" if r.get("contact_rate") is None else f"{r['contact_rate']:.2f}"
            mmc = "-" if r["mmc"] is None else f"{r['mmc']:.3f}"
            print(f"| {r['label']} | {r['success_rate']:.2f} | {r['collision_rate']:.2f} | {r['timeout_rate']:.2f} | "
                  f"{mmc} | {r['avg_min_distance']:.3f} | {r['min_min_distance']:.3f} | {contact} | "
                  f"{r['mean_episode_cost']:.2f} | {paper} |")
        return
    print(f"{a.dataset}, split {a.split} ({rows[0]['tasks']} tasks), deterministic policy\n")
    print("| policy | SR % | CR % | timeout % | MMC m | mean episode cost | paper SR % | paper CR % | paper MMC m |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        mmc = "-" if r["mmc"] is None else f"{r['mmc']:.3f}"
        ps = PAPER.get(r["label"])
        paper = " | ".join(f"{x}" for x in ps) if ps else "- | - | -"
        print(f"| {r['label']} | {r['success_rate']:.2f} | {r['collision_rate']:.2f} | {r['timeout_rate']:.2f} | "
              f"{mmc} | {r['mean_episode_cost']:.2f} | {paper} |")


def reference_distances(traj_dir):
    """tests/validation.py's figures from navenv-eval's trajectory lines: the per-step distance
    after each action (step 0, the reset, is not one; the reference records min_beam after
    env.step)."""
    means, mins = [], []
    for path in sorted(glob.glob(os.path.join(traj_dir, "*.jsonl"))):
        with open(path) as f:
            d = [json.loads(line)["min_clearance"] for line in f][1:]
        means.append(statistics.fmean(d))
        mins.append(min(d))
    return {"avg_min_distance": statistics.fmean(means), "min_min_distance": min(mins)}


if __name__ == "__main__":
    main()
