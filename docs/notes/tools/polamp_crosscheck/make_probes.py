#!/usr/bin/python3
"""Probe tasks: random start poses close to the blocks of a POLAMP task folder, moving (v up to
v_max, any steering), written in the reference's own task format to OUT_DIR/probe/
(train_map0.txt, with the folder's obstacle_map0.txt), so that a few steps from them exercise
contacts, the beam collision test's blind spots, the cost-zone edge and wide headings far more
often than whole episodes from the reference tasks do. Starts whose car box overlaps a block
(the reference's set_polygon_task check) are not written.

Example: make_probes.py --ref ~/polamp-ref [--n 2000] [--seed 7]
"""
import argparse
import math
import os
import shutil
import sys

import numpy as np

sys.dont_write_bytecode = True
import common  # noqa: E402

GOAL = [18.0, 17.0, 0.0, 0.0, 0.0]   # any pose: the probes run 8 steps, rarely to a goal


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    common.add_path_args(ap)
    ap.add_argument("--n", type=int, default=2000, help="number of probe starts")
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args()
    common.check_ref(ap, args.ref, wrapper=False)
    common.check_dir(ap, "--task-dir", args.task_dir, ["obstacle_map0.txt"])
    common.import_reference(args.ref, wrapper=False)
    from polamp_env.lib.structures import State, Vehicle
    from polamp_env.lib.utils_operations import readObstacleMap, intersectPolygons, Point

    def bb(x, y, th, hl, hw):
        c, s = math.cos(th), math.sin(th)
        v = [Point(c * a - s * b + x, s * a + c * b + y) for a, b in [(-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw)]]
        return [(v[i], v[(i + 1) % 4]) for i in range(4)]

    out = os.path.join(args.out_dir, "probe")
    os.makedirs(out, exist_ok=True)
    shutil.copy(os.path.join(args.task_dir, "obstacle_map0.txt"), out)
    # Obstacle rows are x, y, theta, half width, half length.
    obst = [bb(o[0], o[1], o[2], o[4], o[3]) for o in readObstacleMap(os.path.join(args.task_dir, "obstacle_map0.txt"))]
    car = common.ref_json(args.ref, "polamp_env/configs/car_configs.json")
    veh = Vehicle(car)
    rng = np.random.RandomState(args.seed)
    lines = []
    while len(lines) < args.n:
        x, y = rng.uniform(-4, 40), rng.uniform(-6, 40)
        th = rng.uniform(-math.pi, math.pi)
        c = veh.shift_state(State([x, y, th, 0, 0]))   # the box is centred ahead of the state point
        box = bb(c.x, c.y, th, car["length"] / 2, car["width"] / 2)
        near = bb(c.x, c.y, th, car["length"] / 2 + 1.5, car["width"] / 2 + 1.5)
        if any(intersectPolygons(o, box) for o in obst):
            continue
        if not any(intersectPolygons(o, near) for o in obst):
            continue
        v = rng.uniform(0.5, 10 / 3.6)
        steer = rng.uniform(-math.pi / 4, math.pi / 4)
        lines.append("".join(f"{q!r}\t" for q in [x, y, th, v, steer] + GOAL))
    with open(os.path.join(out, "train_map0.txt"), "w") as f:
        f.write(f"{args.n}\n")
        for ln in lines:
            f.write(ln + "\n")
    print(f"wrote {args.n} probe tasks to {out}")


if __name__ == "__main__":
    main()
