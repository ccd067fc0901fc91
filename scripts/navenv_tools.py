"""Helpers shared by the evaluation and benchmark scripts (Debian's /usr/bin/python3)."""
import json
import os
import subprocess
import sys


def tool(build, name):
    """A program of the build: every program is in <build>/bin."""
    path = os.path.join(build, "bin", name)
    if os.path.isfile(path) and os.access(path, os.X_OK):
        return path
    sys.exit(f"{os.path.basename(sys.argv[0])}: {name} not found in {os.path.dirname(path)} "
             "(build it first)")


def curve_split(curve):
    """The split a checkpoint curve file was evaluated on, for labels: val_curve.csv -> val,
    tune_curve.csv -> tune (eval_checkpoints.py --curve)."""
    return "val" if curve == "val_curve.csv" else os.path.splitext(curve)[0].replace("_curve", "")


def evaluate(build, policy, dataset, split="val", trajectories=None):
    """navenv-eval --json of one policy (deterministic, every task of the split once), as a dict;
    with `trajectories`, every step is also written there (<split>_task<NNN>.jsonl)."""
    extra = ["--trajectories", trajectories] if trajectories else []
    p = subprocess.run([tool(build, "navenv-eval"), "--policy", policy, "--dataset", dataset, "--split", split,
                        "--json"] + extra, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit(f"{os.path.basename(sys.argv[0])}: navenv-eval failed on {policy}:\n{p.stderr}")
    return json.loads(p.stdout)
