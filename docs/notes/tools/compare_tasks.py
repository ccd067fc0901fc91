#!/usr/bin/python3
"""Compare the tasks of a generated dataset with imported reference POLAMP tasks.

Both files are navenv dataset JSON (navenv-dataset generate / import-polamp), so both hold
rear-axle states. Prints Markdown tables: clearance of the start and goal car bodies, positions
(integer grid, ranges), start-goal distances between rear and between front axles, headings
(offsets from the start-goal line between front axles, their joint distribution), whether the
straight start-goal line passes through or near an obstacle, and for the safety layout the goal
regions per type.

  navenv-dataset import-polamp ../shared/polamp/safety -o /tmp/ref-safety.json
  /usr/bin/python3 docs/notes/tools/compare_tasks.py datasets/safety.json /tmp/ref-safety.json
"""
import argparse
import json
import math
import os

import numpy as np

L, LENGTH, WIDTH, REAR_OVERHANG = 2.5, 3.8, 2.0, 0.65  # the default vehicle (spec section 2)
CENTRE = LENGTH / 2 - REAR_OVERHANG  # rear axle to body centre, 1.25 m


def corners(cx, cy, theta, hl, hw):
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[cx + c * dx - s * dy, cy + s * dx + c * dy]
                     for dx, dy in ((-hl, -hw), (hl, -hw), (hl, hw), (-hl, hw))])


def car_corners(st):
    t = st["theta"]
    return corners(st["x"] + CENTRE * math.cos(t), st["y"] + CENTRE * math.sin(t), t,
                   LENGTH / 2, WIDTH / 2)


def point_segment(p, a, b):
    ab = b - a
    u = np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0)
    return np.linalg.norm(p - (a + u * ab))


def overlap(p, q):
    """Separating-axis test of two convex quadrilaterals."""
    for poly in (p, q):
        for i in range(4):
            e = poly[(i + 1) % 4] - poly[i]
            n = np.array([-e[1], e[0]])
            a, b = p @ n, q @ n
            if a.max() < b.min() or b.max() < a.min():
                return False
    return True


def rect_distance(p, q):
    """Distance between two rectangles given by corners; 0 when they overlap."""
    if overlap(p, q):
        return 0.0
    d = math.inf
    for P, Q in ((p, q), (q, p)):
        for v in P:
            for i in range(4):
                d = min(d, point_segment(v, Q[i], Q[(i + 1) % 4]))
    return d


def clearance(st, obstacles):
    car = car_corners(st)
    return min(rect_distance(car, o) for o in obstacles)


def segment_distance(a, b, rect):
    """Distance from the segment a-b to a rectangle given by corners; 0 when they meet."""
    if overlap(np.array([a, b, b, a]), rect):
        return 0.0
    d = min(point_segment(v, a, b) for v in rect)
    for i in range(4):
        d = min(d, point_segment(a, rect[i], rect[(i + 1) % 4]),
                point_segment(b, rect[i], rect[(i + 1) % 4]))
    return d


def front(st):
    return (st["x"] + L * math.cos(st["theta"]), st["y"] + L * math.sin(st["theta"]))


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def load(path):
    d = json.load(open(path))
    maps = [[corners(o["cx"], o["cy"], o["theta"], o["half_length"], o["half_width"])
             for o in m["obstacles"]] for m in d["maps"]]
    tasks = d["splits"]["train"] + d["splits"].get("val", [])
    return d, maps, tasks


def on_grid(v):
    return abs(v - round(v)) < 1e-9


def stats(tasks, maps):
    s = {}
    for which in ("start", "goal"):
        c = np.array([clearance(t[which], maps[t["map"]]) for t in tasks])
        s[which + "_clear"] = c
        s[which + "_grid"] = np.mean([on_grid(t[which]["x"]) and on_grid(t[which]["y"])
                                      for t in tasks])
        fr = [front(t[which]) for t in tasks]
        s[which + "_fgrid"] = np.mean([on_grid(x) and on_grid(y) for x, y in fr])
        # The reference's goals favour the 5 m lattice {5, ..., 30}^2 (front axle).
        s[which + "_lattice"] = np.mean([on_grid(x / 5) and on_grid(y / 5) and 5 <= round(x) <= 30
                                         and 5 <= round(y) <= 30 for x, y in fr])
        s[which + "_xy"] = np.array([[t[which]["x"], t[which]["y"]] for t in tasks])
        inside = [np.all((car_corners(t[which]) >= 0) & (car_corners(t[which]) <= 40))
                  for t in tasks]
        s[which + "_inside40"] = np.mean(inside)
    s["d_rear"] = np.array([math.hypot(t["goal"]["x"] - t["start"]["x"],
                                       t["goal"]["y"] - t["start"]["y"]) for t in tasks])
    s["d_front"] = np.array([math.dist(front(t["start"]), front(t["goal"])) for t in tasks])
    s["dtheta"] = np.array([abs(wrap(t["goal"]["theta"] - t["start"]["theta"])) for t in tasks])
    # Headings against the line from the start's front axle to the goal's (the files' points).
    line = [math.atan2(front(t["goal"])[1] - front(t["start"])[1],
                       front(t["goal"])[0] - front(t["start"])[0]) for t in tasks]
    for which in ("start", "goal"):
        off = np.degrees([wrap(t[which]["theta"] - a) for t, a in zip(tasks, line)])
        s[which + "_signed"] = off
        s[which + "_off"] = np.abs(off)
        s[which + "_off5"] = np.mean(np.abs(off - 5 * np.round(off / 5)) < 1e-6)
    s["goal_v"] = np.array([t["goal"]["v"] for t in tasks])
    # How close the straight line between the rear axles comes to an obstacle: 0 when a wall
    # stands between start and goal; under 1 m (half the car's width) the car cannot drive it.
    s["line_clear"] = np.array([
        min(segment_distance(np.array([t["start"]["x"], t["start"]["y"]]),
                             np.array([t["goal"]["x"], t["goal"]["y"]]), o)
            for o in maps[t["map"]]) for t in tasks])
    return s


def q(a, fmt="{:.2f}"):
    """min / 5 % / median / max."""
    return " / ".join(fmt.format(v) for v in (a.min(), np.percentile(a, 5), np.median(a), a.max()))


def rng(a):
    return "[{:.2f}, {:.2f}]".format(a.min(), a.max())


def pct(a):
    return "{:.1%}".format(np.mean(a))


def within50(s):
    return (s["start_off"] <= 50 + 1e-6) & (s["goal_off"] <= 50 + 1e-6)


def signs(s):
    p = s["start_signed"] * s["goal_signed"]
    return "{:.0%} / {:.0%}".format(np.mean(p < -1e-6), np.mean(p > 1e-6))


def arc(s):
    return np.abs(s["start_signed"] + s["goal_signed"]) <= 15 + 1e-6


def change75(s):
    return np.abs(s["goal_signed"] - s["start_signed"]) > 75 + 1e-6


def table(gen, ref, names):
    rows = [
        ("tasks (train + val)", str(len(gen["d_rear"])), str(len(ref["d_rear"]))),
        ("start body to obstacle, m: min / 5% / median / max",
         q(gen["start_clear"]), q(ref["start_clear"])),
        ("goal body to obstacle, m: min / 5% / median / max",
         q(gen["goal_clear"]), q(ref["goal_clear"])),
        ("starts within 0.5 m of an obstacle",
         "{:.1%}".format(np.mean(gen["start_clear"] <= 0.5)),
         "{:.1%}".format(np.mean(ref["start_clear"] <= 0.5))),
        ("goals within 0.5 m of an obstacle",
         "{:.1%}".format(np.mean(gen["goal_clear"] <= 0.5)),
         "{:.1%}".format(np.mean(ref["goal_clear"] <= 0.5))),
        ("rear axle on the integer grid (start, goal)",
         "{:.0%}, {:.0%}".format(gen["start_grid"], gen["goal_grid"]),
         "{:.0%}, {:.0%}".format(ref["start_grid"], ref["goal_grid"])),
        ("start rear axle x range, y range",
         rng(gen["start_xy"][:, 0]) + ", " + rng(gen["start_xy"][:, 1]),
         rng(ref["start_xy"][:, 0]) + ", " + rng(ref["start_xy"][:, 1])),
        ("goal rear axle x range, y range",
         rng(gen["goal_xy"][:, 0]) + ", " + rng(gen["goal_xy"][:, 1]),
         rng(ref["goal_xy"][:, 0]) + ", " + rng(ref["goal_xy"][:, 1])),
        ("car inside the 40 x 40 square (start, goal)",
         "{:.0%}, {:.0%}".format(gen["start_inside40"], gen["goal_inside40"]),
         "{:.0%}, {:.0%}".format(ref["start_inside40"], ref["goal_inside40"])),
        ("start-goal distance, rear axles, m: min / 5% / median / max",
         q(gen["d_rear"]), q(ref["d_rear"])),
        ("start-goal distance, front axles, m: min / 5% / median / max",
         q(gen["d_front"]), q(ref["d_front"])),
        ("heading change abs(goal - start), deg: min / 5% / median / max",
         q(np.degrees(gen["dtheta"]), "{:.0f}"), q(np.degrees(ref["dtheta"]), "{:.0f}")),
        ("start heading off the start-goal line (front axles), abs, deg: min / 5% / median / max",
         q(gen["start_off"], "{:.0f}"), q(ref["start_off"], "{:.0f}")),
        ("goal heading off the start-goal line (front axles), abs, deg: min / 5% / median / max",
         q(gen["goal_off"], "{:.0f}"), q(ref["goal_off"], "{:.0f}")),
        ("those two offsets on whole multiples of 5 deg (start, goal)",
         "{:.0%}, {:.0%}".format(gen["start_off5"], gen["goal_off5"]),
         "{:.0%}, {:.0%}".format(ref["start_off5"], ref["goal_off5"])),
        ("front axle on the integer grid (start, goal)",
         "{:.0%}, {:.0%}".format(gen["start_fgrid"], gen["goal_fgrid"]),
         "{:.0%}, {:.0%}".format(ref["start_fgrid"], ref["goal_fgrid"])),
        ("front axle on the 5 m lattice {5, ..., 30}^2 (start, goal)",
         "{:.1%}, {:.1%}".format(gen["start_lattice"], gen["goal_lattice"]),
         "{:.1%}, {:.1%}".format(ref["start_lattice"], ref["goal_lattice"])),
        ("both offsets within 50 deg of the line", pct(within50(gen)), pct(within50(ref))),
        ("correlation of the signed start and goal offsets",
         "{:.2f}".format(np.corrcoef(gen["start_signed"], gen["goal_signed"])[0, 1]),
         "{:.2f}".format(np.corrcoef(ref["start_signed"], ref["goal_signed"])[0, 1])),
        ("offsets of opposite sign / same sign (arc-like / S-like)", signs(gen), signs(ref)),
        ("abs(start + goal offset) <= 15 deg", pct(arc(gen)), pct(arc(ref))),
        ("abs(goal - start offset) > 75 deg", pct(change75(gen)), pct(change75(ref))),
        ("goal speed, m/s: mean", "{:.2f}".format(gen["goal_v"].mean()),
         "{:.2f}".format(ref["goal_v"].mean())),
        ("straight start-goal line (rear axles) through an obstacle / within 1 m of one",
         "{:.1%} / {:.1%}".format(np.mean(gen["line_clear"] == 0), np.mean(gen["line_clear"] < 1)),
         "{:.1%} / {:.1%}".format(np.mean(ref["line_clear"] == 0), np.mean(ref["line_clear"] < 1))),
    ]
    out = ["| | {} | {} |".format(*names), "|---|---|---|"]
    out += ["| {} | {} | {} |".format(*r) for r in rows]
    return "\n".join(out)


def safety_type(g):
    """Goal type 1..7 of the safety table, from heading and side (spec section 10)."""
    t, y = g["theta"], g["y"]
    if abs(abs(t) - math.pi) < 1e-3:
        return 1 if y < 17 else 2
    if abs(t + math.pi / 2) < 1e-3:
        return 5
    if abs(t - math.pi / 2) < 1e-3:
        return 6
    if abs(t) < 1e-3:
        return 3 if y < 8 else (4 if y > 25 else 7)
    return 0


def safety_table(gen_tasks, ref_tasks, gen_maps, ref_maps, names):
    out = ["| type | {0} goal rear axle x, y | {1} goal rear axle x, y | {0} / {1} goal "
           "clearance min, m |".format(*names), "|---|---|---|---|"]
    for k in range(1, 8):
        row = ["{}".format(k)]
        cl = []
        for tasks, maps in ((gen_tasks, gen_maps), (ref_tasks, ref_maps)):
            sel = [t for t in tasks if safety_type(t["goal"]) == k]
            xy = np.array([[t["goal"]["x"], t["goal"]["y"]] for t in sel])
            row.append("{}, {} (n = {})".format(rng(xy[:, 0]), rng(xy[:, 1]), len(sel)))
            cl.append(min(clearance(t["goal"], maps[t["map"]]) for t in sel))
        row.append("{:.2f} / {:.2f}".format(*cl))
        out.append("| " + " | ".join(row) + " |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("generated")
    ap.add_argument("reference")
    args = ap.parse_args()
    gd, gmaps, gtasks = load(args.generated)
    rd, rmaps, rtasks = load(args.reference)
    names = (os.path.splitext(os.path.basename(args.generated))[0], "reference " + rd["name"] + "/")
    print(table(stats(gtasks, gmaps), stats(rtasks, rmaps), names))
    if len(gmaps) == 1 and len(rmaps) == 1:
        print()
        print(safety_table(gtasks, rtasks, gmaps, rmaps, names))


if __name__ == "__main__":
    main()
