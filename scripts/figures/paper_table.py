#!/usr/bin/python3
"""The paper's comparison table: evaluates policies with navenv-eval (deterministic, every task of
the split once) and prints SR / CR / MMC / mean episode cost beside the paper's figures.

Usage: scripts/figures/paper_table.py [--build DIR] [--dataset datasets/safety.json] [--split val]
                              PPO=agent/policies/ppo-safety.json LPPO=agent/policies/lppo-safety.json
Labels PPO and LPPO get the paper's row (TAROS 2023, validation set); other labels print alone.
"""
import argparse
import json
import os
import sys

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
    a = ap.parse_args()
    tool(a.build, "navenv-eval")  # fail early when it is not built
    rows = []
    for spec in a.policies:
        if "=" not in spec:
            sys.exit(f"paper_table.py: {spec}: expected LABEL=POLICY")
        label, path = spec.split("=", 1)
        r = evaluate(a.build, path, a.dataset, a.split)
        r["label"] = label
        rows.append(r)
    if a.json:
        print(json.dumps([{k: r[k] for k in ("label", "policy", "tasks", "success_rate", "collision_rate",
                                             "timeout_rate", "mmc", "mean_episode_cost")} for r in rows], indent=1))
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


if __name__ == "__main__":
    main()
