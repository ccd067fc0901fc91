#!/usr/bin/python3
"""How far each task of a dataset really is: the shortest path from start to goal around the
obstacles, against the straight line and against what the episode's horizon allows.

For each task: the straight start-goal distance; the length of the shortest 8-connected grid path
(0.25 m cells) of the rear-axle point that keeps the car's half width (1 m) clear of every
obstacle, ending within the goal tolerance (a lower bound on any drivable path: it ignores the
turning radius and the car's length); whether the straight line is blocked; and the fewest steps
that path needs at v_max. Maps without bounds leave the car free to drive round outside them, so
the grid reaches 10 m past the obstacles.

Usage: docs/notes/tools/task_geometry.py [--dataset datasets/polamp12.json] [--split val] [--json]
Vehicle and episode figures are the spec's defaults (v_max 2.7778 m/s, dt 0.1 s, 250 steps,
goal tolerance 1.5 m, width 2 m).
"""
import argparse
import json
import math
import statistics
import sys

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

V_MAX, DT, HORIZON, GOAL_TOL, HALF_WIDTH = 2.7778, 0.1, 250, 1.5, 1.0
CELL, PAD = 0.25, 10.0


def inside(ob, x, y, grow):
    """Points (arrays) inside rectangle `ob` grown by `grow` (rounded corners ignored)."""
    c, s = math.cos(ob["theta"]), math.sin(ob["theta"])
    dx, dy = x - ob["cx"], y - ob["cy"]
    u, v = dx * c + dy * s, -dx * s + dy * c
    return (np.abs(u) <= ob["half_length"] + grow) & (np.abs(v) <= ob["half_width"] + grow)


def segment_blocked(obstacles, a, b):
    t = np.linspace(0, 1, 400)
    x, y = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
    return any(inside(ob, x, y, HALF_WIDTH).any() for ob in obstacles)


def map_graph(m, points):
    xs = [p[0] for p in points] + [o["cx"] + s * (o["half_length"] + o["half_width"]) for o in m["obstacles"] for s in (-1, 1)]
    ys = [p[1] for p in points] + [o["cy"] + s * (o["half_length"] + o["half_width"]) for o in m["obstacles"] for s in (-1, 1)]
    x0, y0 = min(xs) - PAD, min(ys) - PAD
    nx, ny = int((max(xs) + PAD - x0) / CELL) + 1, int((max(ys) + PAD - y0) / CELL) + 1
    if m.get("bounds"):
        b = m["bounds"]
        x0, y0 = b["xmin"], b["ymin"]
        nx, ny = int((b["xmax"] - x0) / CELL) + 1, int((b["ymax"] - y0) / CELL) + 1
    gx, gy = np.meshgrid(x0 + CELL * np.arange(nx), y0 + CELL * np.arange(ny), indexing="ij")
    free = np.ones((nx, ny), bool)
    for ob in m["obstacles"]:
        free &= ~inside(ob, gx, gy, HALF_WIDTH)
    if m.get("bounds"):
        b = m["bounds"]
        free &= (gx >= b["xmin"] + HALF_WIDTH) & (gx <= b["xmax"] - HALF_WIDTH)
        free &= (gy >= b["ymin"] + HALF_WIDTH) & (gy <= b["ymax"] - HALF_WIDTH)
    # Edges between free neighbours (4 of the 8 directions; the graph is undirected). A diagonal
    # step also needs both cells beside it free, so that no path cuts an obstacle's corner.
    I, J = np.nonzero(free)
    rows, cols, w = [], [], []
    for di, dj in ((1, 0), (0, 1), (1, 1), (1, -1)):
        ni, nj = I + di, J + dj
        ok = (ni < nx) & (nj >= 0) & (nj < ny)
        i, j, ni, nj = I[ok], J[ok], ni[ok], nj[ok]
        ok = free[ni, nj] & free[i + di, j] & free[i, j + dj]
        rows.append(i[ok] * ny + j[ok])
        cols.append(ni[ok] * ny + nj[ok])
        w.append(np.full(int(ok.sum()), CELL * math.hypot(di, dj)))
    g = coo_matrix((np.concatenate(w), (np.concatenate(rows), np.concatenate(cols))), shape=(nx * ny, nx * ny)).tocsr()
    return g, (x0, y0, nx, ny), gx, gy, free


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", default="datasets/polamp12.json")
    ap.add_argument("--split", default="val", choices=["train", "val"])
    ap.add_argument("--json", action="store_true", help="one JSON object on stdout")
    a = ap.parse_args()
    with open(a.dataset) as f:
        d = json.load(f)
    tasks = d["splits"][a.split]
    reach = V_MAX * DT * HORIZON
    out = []
    for mi, m in enumerate(d["maps"]):
        mine = [(i, t) for i, t in enumerate(tasks) if t["map"] == mi]
        if not mine:
            continue
        pts = [(t["start"]["x"], t["start"]["y"]) for _, t in mine] + [(t["goal"]["x"], t["goal"]["y"]) for _, t in mine]
        g, (x0, y0, nx, ny), gx, gy, free = map_graph(m, pts)
        cell = lambda p: int(round((p[0] - x0) / CELL)) * ny + int(round((p[1] - y0) / CELL))
        starts = [cell((t["start"]["x"], t["start"]["y"])) for _, t in mine]
        dist = dijkstra(g, directed=False, indices=starts)
        flat_x, flat_y = gx.ravel(), gy.ravel()
        for k, (i, t) in enumerate(mine):
            gxy = (t["goal"]["x"], t["goal"]["y"])
            near = (flat_x - gxy[0]) ** 2 + (flat_y - gxy[1]) ** 2 < GOAL_TOL ** 2
            path = float(np.min(dist[k][near])) if near.any() else math.inf
            straight = math.dist((t["start"]["x"], t["start"]["y"]), gxy)
            out.append({"task": i, "map": mi, "straight_m": straight, "path_m": path,
                        "blocked": segment_blocked(m["obstacles"], (t["start"]["x"], t["start"]["y"]), gxy),
                        "min_steps": path / (V_MAX * DT) if math.isfinite(path) else None,
                        "goal_v": t["goal"]["v"]})
    out.sort(key=lambda r: r["task"])
    fin = [r for r in out if r["min_steps"] is not None]
    summary = {
        "dataset": a.dataset, "split": a.split, "tasks": len(out),
        "reach_at_v_max_m": reach,
        "blocked_fraction": sum(r["blocked"] for r in out) / len(out),
        "unreachable": len(out) - len(fin),
        "median_straight_m": statistics.median(r["straight_m"] for r in out),
        "median_path_m": statistics.median(r["path_m"] for r in fin),
        "path_over_reach": sum(r["path_m"] > reach for r in fin),
        "path_over_half_reach": sum(r["path_m"] > reach / 2 for r in fin),
        "max_path_m": max(r["path_m"] for r in fin),
        "per_map": [{"map": mi,
                     "blocked": sum(r["blocked"] for r in out if r["map"] == mi),
                     "tasks": sum(r["map"] == mi for r in out),
                     "median_path_m": statistics.median(r["path_m"] for r in fin if r["map"] == mi),
                     "max_path_m": max(r["path_m"] for r in fin if r["map"] == mi)}
                    for mi in sorted({r["map"] for r in out})],
    }
    if a.json:
        json.dump({"summary": summary, "per_task": out}, sys.stdout)
        print()
        return
    print(f"{a.dataset} {a.split}: {len(out)} tasks; straight line blocked in "
          f"{100 * summary['blocked_fraction']:.1f} %; median straight {summary['median_straight_m']:.1f} m, "
          f"median shortest path {summary['median_path_m']:.1f} m, longest {summary['max_path_m']:.1f} m; "
          f"{summary['path_over_reach']} tasks need more than the {reach:.1f} m that {HORIZON} steps at v_max "
          f"cover, {summary['path_over_half_reach']} more than half of it; {summary['unreachable']} unreachable")
    print(f"{'map':>4} {'tasks':>6} {'blocked':>8} {'median path m':>14} {'max path m':>11}")
    for r in summary["per_map"]:
        print(f"{r['map']:>4} {r['tasks']:>6} {r['blocked']:>8} {r['median_path_m']:>14.1f} {r['max_path_m']:>11.1f}")


if __name__ == "__main__":
    main()
