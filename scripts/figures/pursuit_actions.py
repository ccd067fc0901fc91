#!/usr/bin/python3
"""Scripted pure-pursuit driver: writes an `a,omega` actions CSV for navenv-replay.

Not a policy: an open-loop action list for pictures and smoke tests. It simulates the
kinematic bicycle of spec section 1 (default vehicle) along the polyline start -> waypoints ->
goal, slowing down while the steering lags behind its target, until it is within 1 m of the
goal or 250 steps have passed. navenv-replay then drives the real env with these actions.

usage: pursuit_actions.py DATASET SPLIT TASK SPEED OUT.csv [X,Y ...]
"""
import json
import math
import sys

L, DT, A_MAX, W_MAX, G_MAX, V_MAX = 2.5, 0.1, 5.0, 0.2617994, math.pi / 4, 2.7778
LOOKAHEAD = 3.0


def clip(x, lo, hi):
    return max(lo, min(hi, x))


def main(argv):
    if len(argv) < 6:
        sys.exit(__doc__)
    dataset, split, task, speed, out = argv[1], argv[2], int(argv[3]), float(argv[4]), argv[5]
    waypoints = [tuple(map(float, p.split(","))) for p in argv[6:]]
    with open(dataset) as f:
        t = json.load(f)["splits"][split][task]
    s, g = t["start"], t["goal"]
    x, y, th, v, gm = s["x"], s["y"], s["theta"], s["v"], s["gamma"]
    path = [(x, y)] + waypoints + [(g["x"], g["y"])]
    seg, actions = 0, []
    for _ in range(250):
        if math.hypot(g["x"] - x, g["y"] - y) < 1.0:
            break
        while seg < len(path) - 2 and math.hypot(path[seg + 1][0] - x, path[seg + 1][1] - y) < LOOKAHEAD:
            seg += 1
        tx, ty = path[seg + 1]
        alpha = math.atan2(ty - y, tx - x) - th
        alpha = math.atan2(math.sin(alpha), math.cos(alpha))
        ld = max(math.hypot(tx - x, ty - y), 0.5)
        g_target = clip(math.atan2(2 * L * math.sin(alpha), ld), -G_MAX, G_MAX)
        v_target = speed * max(0.35, 1 - abs(g_target - gm) / 0.5)
        a = clip((v_target - v) / DT, -A_MAX, A_MAX)
        w = clip((g_target - gm) / DT, -W_MAX, W_MAX)
        actions.append((a, w))
        v = clip(v + a * DT, 0, V_MAX)
        gm = clip(gm + w * DT, -G_MAX, G_MAX)
        x += v * math.cos(th) * DT
        y += v * math.sin(th) * DT
        th += v / L * math.tan(gm) * DT
        th = math.atan2(math.sin(th), math.cos(th))
    with open(out, "w") as f:
        f.write("a,omega\n")
        for a, w in actions:
            f.write(f"{a:.6f},{w:.6f}\n")
    print(f"{out}: {len(actions)} actions")


if __name__ == "__main__":
    main(sys.argv)
