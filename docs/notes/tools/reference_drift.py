#!/usr/bin/python3
"""How far the reference POLAMP kinematics and navenv's part with the same actions.

The reference (lib/structures.py, Vehicle.dynamic) integrates the front axle with v the
front-wheel speed: x += v' cos(theta + phi') dt, theta += v'/L sin(phi') dt. navenv integrates
the paper's rear-axle bicycle (env/src/env.cpp, integrate): x += v' cos(theta) dt,
theta += v'/L tan(gamma') dt. Both start from the same car pose at rest (the reference's state
point is the front axle, L ahead of ours) and get the same clipped actions; the table gives the
distance between their rear axles after 10 and 50 steps (docs/env.md, "Differences from the
reference POLAMP env"). Bounds and dt are the spec's defaults (env/include/navenv/env/config.hpp).

Usage: docs/notes/tools/reference_drift.py [--seeds N]
"""
import argparse
import math
import random
import statistics

L, DT = 2.5, 0.1
A_MAX, OMEGA_MAX, GAMMA_MAX, V_MIN, V_MAX = 5.0, 0.2617994, math.pi / 4, 0.0, 2.7778


def clip(x, lo, hi):
    return max(lo, min(hi, x))


def navenv_step(s, a, om):
    x, y, th, v, g = s
    v = clip(v + clip(a, -A_MAX, A_MAX) * DT, V_MIN, V_MAX)
    g = clip(g + clip(om, -OMEGA_MAX, OMEGA_MAX) * DT, -GAMMA_MAX, GAMMA_MAX)
    return (x + v * math.cos(th) * DT, y + v * math.sin(th) * DT, th + v / L * math.tan(g) * DT, v, g)


def reference_step(s, a, om):
    x, y, th, v, phi = s  # x, y: front axle
    v = clip(v + clip(a, -A_MAX, A_MAX) * DT, V_MIN, V_MAX)
    phi = clip(phi + clip(om, -OMEGA_MAX, OMEGA_MAX) * DT, -GAMMA_MAX, GAMMA_MAX)
    return (x + v * math.cos(th + phi) * DT, y + v * math.sin(th + phi) * DT,
            th + v / L * math.sin(phi) * DT, v, phi)


def drift(actions, steps):
    ours = (0.0, 0.0, 0.0, 0.0, 0.0)
    ref = (L, 0.0, 0.0, 0.0, 0.0)  # the same car: its front axle
    out = {}
    for t, (a, om) in enumerate(actions[:max(steps)], start=1):
        ours, ref = navenv_step(ours, a, om), reference_step(ref, a, om)
        if t in steps:
            rx, ry = ref[0] - L * math.cos(ref[2]), ref[1] - L * math.sin(ref[2])
            out[t] = math.hypot(rx - ours[0], ry - ours[1])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, default=200, help="random action sequences")
    args = ap.parse_args()
    steps = (10, 50)
    print("| actions | after 10 steps | after 50 steps |")
    print("|---|---|---|")
    for name, om in (("a = 2.5, omega = omega_max (steady turn)", OMEGA_MAX),
                     ("a = 2.5, omega = omega_max / 2", OMEGA_MAX / 2)):
        d = drift([(2.5, om)] * 50, steps)
        print(f"| {name} | {100 * d[10]:.1f} cm | {d[50]:.2f} m |")
    runs = []
    for seed in range(args.seeds):
        rng = random.Random(seed)
        acts = [(rng.uniform(-A_MAX, A_MAX), rng.uniform(-OMEGA_MAX, OMEGA_MAX)) for _ in range(50)]
        runs.append(drift(acts, steps))
    med = {t: statistics.median(r[t] for r in runs) for t in steps}
    print(f"| uniform random actions, median of {args.seeds} | {1000 * med[10]:.2f} mm | "
          f"{100 * med[50]:.1f} cm |")


if __name__ == "__main__":
    main()
