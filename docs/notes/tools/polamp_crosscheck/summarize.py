#!/usr/bin/python3
"""Print the figures of compare.py's NAME.summary.json files: one block per run, then a table.

A run "agrees" when no flag or episode length differs and every continuous difference (state,
beams after rounding the reference's to float32, shortest beam, observations, reward, cost,
episode sums) is at most 1e-6. The negative controls (names control-*) must not agree.

Example: summarize.py [--out-dir runs/polamp-crosscheck] [FILE.summary.json ...]
"""
import argparse
import glob
import json
import os
import sys

sys.dont_write_bytecode = True
import common  # noqa: E402

TOL = 1e-6   # rounding residuals are about 1e-13 (double) or 0 (float32 beams vs float32)
CONTINUOUS = ["x", "y", "theta", "v", "steer", "beams_f32", "min_beam", "obs", "reward", "cost", "wrapper_obs"]


def agrees(s):
    m = s["max_abs_diff"]
    return (not any(s["flag_differences"].values()) and all(m[k] <= TOL for k in CONTINUOUS)
            and s["episode_return_max_abs_diff"] <= TOL and s["episode_cost_max_abs_diff"] <= TOL)


def print_block(s, title=None):
    m, c, fd = s["max_abs_diff"], s["reference_step_counts"], s["flag_differences"]
    print(f"== {title or s.get('name', '')}: mode {s['mode']}, actions {s['actions']}, "
          f"navenv config {s['navenv_config']}")
    print(f"   episodes {s['episodes']}, compared steps {s['steps']} (+{s['episodes']} resets)")
    print(f"   flag differences: collision {fd['collision']}, goal {fd['goal']}, done {fd['done']}, "
          f"over_speed {fd['over_speed']}, over_steer {fd['over_steer']}, episode length {fd['length']}")
    print(f"   max |diff|: x {m['x']:.3g} m, y {m['y']:.3g} m, theta {m['theta']:.3g} rad (raw {m['theta_raw']:.3g}), "
          f"v {m['v']:.3g}, steer {m['steer']:.3g} rad")
    print(f"               beams {m['beams']:.3g} m (ref rounded to float32: {m['beams_f32']:.3g}), "
          f"min beam {m['min_beam']:.3g} m, obs {m['obs']:.3g}, reward {m['reward']:.3g}, cost {m['cost']:.3g}"
          + (f", wrapper obs rebuilt {m['wrapper_obs']:.3g}" if s['mode'] == 'wrapper' else ""))
    print(f"   episode return {s['episode_return_max_abs_diff']:.3g}, episode cost {s['episode_cost_max_abs_diff']:.3g}")
    print(f"   outcomes reference {s['outcomes_reference']}, navenv {s['outcomes_navenv']}")
    print(f"   reference steps: {c}")
    for d in s["first_differences"][:8]:
        print("   diff:", d)
    print(f"   {'agrees' if agrees(s) else 'DIFFERS'}")


def print_table(rows):
    head = ["run", "episodes", "steps", "flags c/g/d/os/ost/len", "x,y", "theta,v,steer", "beams (f32)",
            "min beam", "obs", "reward", "cost", "outcomes navenv", "agrees"]
    out = [head]
    for name, s in rows:
        m, fd = s["max_abs_diff"], s["flag_differences"]
        flags = "/".join(str(fd[k]) for k in ["collision", "goal", "done", "over_speed", "over_steer", "length"])
        outc = ", ".join(f"{v} {k}" for k, v in sorted(s["outcomes_navenv"].items(), key=lambda kv: -kv[1]))
        out.append([name, str(s["episodes"]), str(s["steps"]), flags, f"{max(m['x'], m['y']):.2g}",
                    f"{max(m['theta'], m['v'], m['steer']):.2g}", f"{m['beams']:.2g} ({m['beams_f32']:.2g})",
                    f"{m['min_beam']:.2g}", f"{m['obs']:.2g}", f"{m['reward']:.3g}", f"{m['cost']:.2g}", outc,
                    "yes" if agrees(s) else "no"])
    w = [max(len(r[i]) for r in out) for i in range(len(head))]
    for r in out:
        print("  ".join(x.ljust(w[i]) for i, x in enumerate(r)).rstrip())


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("files", nargs="*", help="summary files (default: OUT_DIR/results/*.summary.json)")
    ap.add_argument("--out-dir", default=os.path.join(common.ROOT, "runs", "polamp-crosscheck"))
    args = ap.parse_args()
    files = args.files or sorted(glob.glob(os.path.join(args.out_dir, "results", "*.summary.json")))
    if not files:
        ap.error(f"no summary files in {os.path.join(args.out_dir, 'results')}")
    rows = []
    for f in files:
        with open(f) as fh:
            s = json.load(fh)
        name = s.get("name") or os.path.basename(f).replace(".summary.json", "")
        print_block(s, name)
        rows.append((name, s))
    print()
    print_table(rows)


if __name__ == "__main__":
    main()
