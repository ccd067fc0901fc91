#!/usr/bin/python3
"""Can the car leave its start pose at all? A policy-free probe of each task of a split, driven in
the env itself (its collision test, its vehicle limits).

The car cannot reverse (v_min = 0) and turns its wheels at most omega_max (0.26 rad/s), so a start
facing an obstacle a few centimetres away may be one that no policy can drive out of. Each task is
probed with three manoeuvres that move as little as possible while they turn the wheels: creep at
0.1 m/s for 3 s with the steering rate at +omega_max, -omega_max or 0, then drive on at 1 m/s with
the wheels held, up to 12 s. A task is "boxed in" when all three collide; the latest of the three
collision steps (`escape_steps`) says how soon: at 0.1 m/s, 10 steps are 10 cm.
The generator's creep check (navenv::start_can_creep, dataset version 3) is the probe's first 3 s:
a polamp12 start whose three probes all collide within 30 steps is drawn again, so on a v3 dataset
every boxed-in start has escape_steps above 30.
The probe proves nothing the other way: a boxed-in task may still have a way out (a weave no
constant manoeuvre finds), and one that is not may still be infeasible further on.

Usage: /usr/bin/python3 docs/notes/tools/start_probe.py [--build build/release] [--dataset datasets/polamp12.json]
                                              [--split val] [--json]
"""
import argparse
import json
import os
import sys

import numpy as np

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), os.pardir, os.pardir, os.pardir))
CREEP_STEPS, PROBE_STEPS = 30, 120
DT = 0.1  # the env config's default step (spec section 1), which make_vec uses here
MANOEUVRES = (("left", 1.0), ("right", -1.0), ("straight", 0.0))


def probe(navenv, dataset, split):
    """Per task of `split`: {"task", "map", "collides": {manoeuvre: step or None}, "boxed_in",
    "escape_steps"} (escape_steps: the latest of the three collision steps, None if one survives)."""
    with open(dataset) as f:
        d = json.load(f)
    tasks = d["splits"][split]
    n = len(tasks)
    hit = {}
    for name, sign in MANOEUVRES:
        # Next-step autoreset: the ending step reports the collision at the top level of info.
        with navenv.make_vec(dataset, n, split=split, order="ordered", autoreset_mode="next-step") as env:
            env.reset()
            omega = float(env.single_action_space.high[1])
            ended = np.zeros(n, bool)
            step = np.full(n, -1)
            a = np.zeros((n, 2), np.float32)
            for t in range(PROBE_STEPS):
                # v = 0.1 m/s after the first step, 1 m/s from step CREEP_STEPS on (a = dv / dt).
                a[:, 0] = 0.1 / DT if t == 0 else (0.9 / DT if t == CREEP_STEPS else 0.0)
                a[:, 1] = sign * omega if t < CREEP_STEPS else 0.0
                _, _, term, trunc, info = env.step(a)
                new = (np.asarray(term) | np.asarray(trunc)) & ~ended
                coll = new & np.asarray(info["collision"]).astype(bool)
                step[coll] = t + 1
                ended |= new
        hit[name] = step
    out = []
    for i, task in enumerate(tasks):
        c = {name: (int(hit[name][i]) if hit[name][i] > 0 else None) for name, _ in MANOEUVRES}
        boxed = all(v is not None for v in c.values())
        out.append({"task": i, "map": int(task["map"]), "collides": c, "boxed_in": boxed,
                    "escape_steps": max(c.values()) if boxed else None})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"), help="build directory")
    ap.add_argument("--dataset", default=os.path.join(ROOT, "datasets", "polamp12.json"))
    ap.add_argument("--split", default="val", choices=("train", "val"))
    ap.add_argument("--json", action="store_true", help="print one JSON object (summary, per_task)")
    a = ap.parse_args()
    sys.path.insert(0, os.path.join(a.build, "python"))
    try:
        import navenv
    except ImportError as e:
        sys.exit(f"start_probe.py: cannot import navenv from {a.build}/python ({e}); build it first")
    try:
        rows = probe(navenv, a.dataset, a.split)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"start_probe.py: {a.dataset}: {e}")
    boxed = [r for r in rows if r["boxed_in"]]
    summary = {"dataset": a.dataset, "split": a.split, "tasks": len(rows), "boxed_in": len(boxed),
               "boxed_in_within_10_steps": sum(r["escape_steps"] <= 10 for r in boxed),
               "boxed_in_tasks": [r["task"] for r in boxed]}
    if a.json:
        json.dump({"summary": summary, "per_task": rows}, sys.stdout)
        print()
        return
    print(f"{a.dataset} {a.split}: {len(boxed)} of {len(rows)} tasks boxed in (all three probes collide), "
          f"{summary['boxed_in_within_10_steps']} of them within 10 steps")
    for r in boxed:
        c = r["collides"]
        print(f"  task {r['task']:4d}  map {r['map']:2d}  collides at step left {c['left']}, right {c['right']}, "
              f"straight {c['straight']}")


if __name__ == "__main__":
    main()
