#!/usr/bin/python3
"""Step-by-step cross-check of navenv's reference profile against the reference POLAMP env.

For each task of a POLAMP task folder and each action seed, the same action sequence is
stepped in
  * the reference (its files from --ref, see README.md): POLAMPEnvironment (SPEIS polamp_env/lib,
    mode "lib") or the study's wrapper GCPOLAMPEnvironment (bark_ml_ris
    envs/goal_polamp_env/env.py, mode "wrapper"), reading the raw task files with its own reader;
  * navenv: navenv-replay on the same folder imported by navenv-dataset, under
    env/configs/polamp.json (mode wrapper) or the same without its goal reward and map edge
    (mode lib), with --nav-keys replaced;
and every step is compared: vehicle state (navenv's rear axle moved to the front axle), lidar
beams, observation, reward, cost and the collision / goal / done / over flags.

Writes OUT/results/NAME.json (summary and per-episode figures) and NAME.summary.json, and prints
the summary (summarize.py).

Example: compare.py --ref ~/polamp-ref --mode lib --actions box --seeds 3 --tasks 70
"""
import argparse
import contextlib
import copy
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.dont_write_bytecode = True    # nothing written into the repository outside runs/
import common  # noqa: E402
import summarize  # noqa: E402

N_BEAMS, N_FEAT, STACK = 39, 10, 4
FRAME = N_BEAMS + N_FEAT
EDGE_BOX = (0.0, -5.0, 36.0, 36.0)   # env/configs/polamp.json episode.edge_box (a diagnostic only)


def reference_config(ref, task_dir, wrapper, risk_agent_velocity, use_velocity_cost):
    from polamp_env.lib.utils_operations import readObstacleMap, readTasks
    tasks = readTasks(os.path.join(task_dir, "train_map0.txt"))
    cfg = {
        "our_env_config": common.ref_json(ref, "polamp_env/configs/environment_configs.json"),
        "reward_config": common.ref_json(ref, "polamp_env/configs/reward_weight_configs.json"),
        "vehicle_config": common.ref_json(ref, "polamp_env/configs/car_configs.json"),
        "tasks": {"map0": tasks},
        # reset(id=i, val_key="map0") is the reference's way to run a chosen task (validation
        # path of envs.py reset); the same set_polygon_task as for training tasks.
        "valTasks": {"map0": copy.deepcopy(tasks)},
        "maps": {"map0": readObstacleMap(os.path.join(task_dir, "obstacle_map0.txt"))},
    }
    if wrapper:
        goal = common.ref_json(ref, "envs/goal_polamp_env/goal_environment_configs.json")
        # Keys the wrapper's 3bd0f27 __init__ reads that the 0269ecd config lacks: the fixed task
        # set (no uniform / random datasets) and the velocity cost, whose threshold is navenv's
        # episode.cost_speed_threshold (0 in the profile).
        goal.update({"dataset": "safety_dataset", "uniform_feasible_train_dataset": False,
                     "random_train_dataset": False, "use_velocity_constraint_cost": use_velocity_cost,
                     "risk_agent_velocity": risk_agent_velocity})
        cfg["goal_our_env_config"] = goal
    return cfg


# lib/ alone has no goal reward (its weights: collision 100, time 1, goal 0) and no map edge; the
# rest of env/configs/polamp.json is the lib's too.
LIB_KEYS = {"reward": {"w_goal": 0.0}, "episode": {"edge_box": None}}


def merge(cfg, keys):
    """Replaces cfg's keys by keys', recursing into objects."""
    for k, v in keys.items():
        if isinstance(v, dict) and isinstance(cfg.get(k), dict):
            merge(cfg[k], v)
        else:
            cfg[k] = v


def make_actions(task, seed, n, kind, max_acc, max_ang_vel):
    """Normalised actions u (the wrapper's input) and the physical ones u * max (the lib's and
    navenv's input; the very product the wrapper forms, so all three get the same doubles)."""
    rng = np.random.RandomState(100003 * seed + task)
    if kind == "box":        # uniform in the action box [-5, 5] x [-15 deg, 15 deg]
        lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    else:                    # wider than the box: both over flags and the clipping occur
        lo = np.array([-2.0 / max_acc, -0.35 / max_ang_vel])
        hi = np.array([6.0 / max_acc, 0.35 / max_ang_vel])
    u = lo + (hi - lo) * rng.random_sample((n, 2))
    phys = [[float(a) * max_acc, float(w) * max_ang_vel] for a, w in u]
    return [[float(a), float(w)] for a, w in u], phys


def ref_state(agent):
    s = agent.current_state
    return [float(s.x), float(s.y), float(s.theta), float(s.v), float(s.steer)]


def run_reference(mode, cfg, task, u, phys):
    """One episode of the reference; returns per-step records (step 0 = reset) and the outcome."""
    from polamp_env.lib.utils_operations import intersectPolygons
    quiet = io.StringIO()    # the reference prints on reset
    if mode == "lib":
        from polamp_env.lib.envs import POLAMPEnvironment
        env = POLAMPEnvironment("polamp_env", copy.deepcopy(cfg))
        with contextlib.redirect_stdout(quiet):
            obs = env.reset(id=task, val_key="map0")
    else:
        from envs.goal_polamp_env.env import GCPOLAMPEnvironment
        env = GCPOLAMPEnvironment("polamp_env", copy.deepcopy(cfg))
        with contextlib.redirect_stdout(quiet):
            od = env.reset(id=task, val_key="map0")
        obs = env._lib_obs_reset
    E = env.environment
    recs = [dict(state=ref_state(E.agent), beams=[float(b) for b in E.get_observation(E.agent.current_state)],
                 min_beam=float(E.min_beam), obs=np.asarray(obs, np.float32))]
    if mode == "wrapper":
        recs[0]["wobs"] = np.asarray(od["observation"], np.float64)
    info = {}
    for k in range(len(phys)):
        if mode == "lib":
            obs, reward, done, info = env.step(phys[k])
            goal = bool(E.was_goal_reached())
        else:
            od, reward, done, info = env.step(u[k])
            obs = env._lib_obs
            goal = bool(info["goal_achieved"])
        # Diagnostic only (not part of the reference's step): does the car box overlap any
        # obstacle by the reference's own SAT test on every obstacle (no beam gating)?
        box = E.getBB(E.agent.dynamic_model.shift_state(E.agent.current_state))
        overlap = any(intersectPolygons(o, box) for o in E.obstacle_segments)
        rec = dict(state=ref_state(E.agent), beams=[float(b) for b in env.beams_observation], overlap=overlap,
                   min_beam=float(E.min_beam), obs=np.asarray(obs, np.float32), reward=float(reward),
                   cost=float(info["cost"]), collision="Collision" in info, goal=goal, done=bool(done),
                   over_speed=bool(E.agent.overSpeeding), over_steer=bool(E.agent.overSteering),
                   zone=not bool(E.clearance_is_enough))
        if mode == "wrapper":
            rec["wobs"] = np.asarray(od["observation"], np.float64)
        recs.append(rec)
        if done:
            break
    last = recs[-1] if len(recs) > 1 else {}
    if last.get("collision"):
        outcome = "collision"
    elif "SoftEps" in info:
        outcome = "failure"      # tests/validation.py: SoftEps in info (step 250) is not a success
    elif last.get("goal"):
        outcome = "success"
    else:
        outcome = "none"         # not ended within --horizon (probe runs)
    return recs, outcome


def install_wrapper_hook():
    """Keep the lib observation the wrapper computes and drops (POLAMPEnvironment.step's return
    and reset's return), so that it can be compared with navenv's observation. Recording only."""
    from envs.goal_polamp_env.env import POLAMPEnvironment as Lib
    orig_step, orig_reset = Lib.step, Lib.reset

    def step(self, action, *a, **kw):
        r = orig_step(self, action, *a, **kw)
        self._lib_obs = r[0]
        return r

    def reset(self, *a, **kw):
        r = orig_reset(self, *a, **kw)
        self._lib_obs_reset = r
        return r
    Lib.step, Lib.reset = step, reset


def run_navenv(replay, config, dataset, task, phys, tmp):
    path = os.path.join(tmp, "actions.csv")
    with open(path, "w") as f:
        f.write("a,omega\n")
        for a, w in phys:
            f.write(f"{a!r},{w!r}\n")    # repr round-trips the doubles
    out = subprocess.run([replay, "--config", config, "--dataset", dataset, "--split", "train",
                          "--task", str(task), "--actions", path], check=True, capture_output=True, text=True)
    return [json.loads(line) for line in out.stdout.splitlines()]


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def nav_front(line, L):
    x, y, th = line["x"], line["y"], line["theta"]
    return [x + L * math.cos(th), y + L * math.sin(th), th, line["v"], line["gamma"]]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    common.add_path_args(ap)
    ap.add_argument("--mode", choices=["lib", "wrapper"], required=True)
    ap.add_argument("--actions", choices=["box", "wide"], default="box",
                    help="box: uniform in the action box; wide: a in [-2, 6], omega in [-0.35, 0.35] rad")
    ap.add_argument("--seeds", type=int, default=3, help="action sequences per task")
    ap.add_argument("--tasks", type=int, default=70, help="the first N tasks of train_map0.txt")
    ap.add_argument("--horizon", type=int, default=250, help="steps at most per episode")
    ap.add_argument("--name", help="results name (default MODE-ACTIONS)")
    ap.add_argument("--out", help="results file (default OUT_DIR/results/NAME.json)")
    ap.add_argument("--nav-config", help="navenv env config instead of the mode's (negative controls)")
    ap.add_argument("--nav-keys", default="{}",
                    help="JSON object of env config keys replaced in the mode's navenv config (variants), "
                         "e.g. '{\"episode\": {\"cost\": \"indicator\"}}'")
    ap.add_argument("--risk-velocity", type=float, default=0.0,
                    help="wrapper's risk_agent_velocity (navenv: episode.cost_speed_threshold)")
    ap.add_argument("--indicator-cost", action="store_true",
                    help="wrapper without use_velocity_constraint_cost (navenv: episode.cost indicator)")
    ap.add_argument("--dataset", help="the task folder already imported for navenv (default: import it "
                                      "into OUT_DIR/imported/)")
    args = ap.parse_args()

    wrapper = args.mode == "wrapper"
    common.check_ref(ap, args.ref, wrapper)
    common.check_dir(ap, "--task-dir", args.task_dir, ["train_map0.txt", "obstacle_map0.txt"])
    replay = common.tool(ap, args.build, "navenv-replay")
    name = args.name or f"{args.mode}-{args.actions}"
    out = args.out or os.path.join(args.out_dir, "results", name + ".json")
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    try:
        keys = json.loads(args.nav_keys)
    except json.JSONDecodeError as e:
        ap.error(f"--nav-keys: not JSON: {e}")
    if not isinstance(keys, dict):
        ap.error("--nav-keys: expected a JSON object")
    if args.nav_config:
        if keys:
            ap.error("--nav-keys replaces keys of the mode's config; give it without --nav-config")
        nav_config = os.path.abspath(args.nav_config)
        if not os.path.isfile(nav_config):
            ap.error(f"no navenv config {nav_config}")
    else:
        # The mode's config is the profile (lib/: without the wrapper's goal reward and map edge)
        # with --nav-keys on top, written where navenv-replay can read it.
        base = os.path.join(common.ROOT, "env", "configs", "polamp.json")
        if not os.path.isfile(base):
            ap.error(f"no navenv config {base}")
        with open(base) as f:
            cfg = json.load(f)
        merge(cfg, LIB_KEYS if not wrapper else {})
        merge(cfg, keys)
        nav_config = os.path.join(args.out_dir, "configs", name + ".json")
        os.makedirs(os.path.dirname(nav_config), exist_ok=True)
        with open(nav_config, "w") as f:
            json.dump(cfg, f, indent=2)

    common.import_reference(args.ref, wrapper)
    from polamp_env.lib.utils_operations import degToRad
    cfg = reference_config(args.ref, args.task_dir, wrapper, risk_agent_velocity=args.risk_velocity,
                           use_velocity_cost=not args.indicator_cost)
    dataset = args.dataset or common.import_tasks(ap, args.build, args.task_dir, args.out_dir)
    with open(dataset) as f:
        nav_tasks = json.load(f)["splits"]["train"]
    # Task i must be the same task on both sides: nothing dropped by the import, one map.
    n_ref = len(cfg["tasks"]["map0"])
    if len(nav_tasks) != n_ref or any(t["map"] != 0 for t in nav_tasks):
        sys.exit(f"compare.py: {dataset} has {len(nav_tasks)} train tasks, {args.task_dir} {n_ref} of map 0")
    if args.tasks > n_ref:
        ap.error(f"--tasks {args.tasks}: {args.task_dir} has {n_ref}")
    car = cfg["vehicle_config"]
    L = car["wheel_base"]
    max_acc, max_ang_vel = car["max_acc"], degToRad(car["max_ang_vel"])
    if wrapper:
        install_wrapper_hook()

    mx = {k: 0.0 for k in ["x", "y", "theta", "v", "steer", "beams", "beams_f32", "min_beam", "obs", "reward",
                           "cost", "wrapper_obs", "theta_raw"]}
    where = {k: None for k in mx}
    flag_names = ["collision", "goal", "done", "over_speed", "over_steer"]
    flag_diff = {k: 0 for k in flag_names + ["length"]}
    first_diffs = []
    episodes = steps = 0
    outcomes_ref, outcomes_nav = {}, {}
    per_episode = []
    obs_newest_frame_only = False
    counts = {"over_speed": 0, "over_steer": 0, "zone_steps": 0, "cost_steps": 0, "goal_steps": 0,
              "missed_contacts": 0, "collisions_outside_edge_box": 0, "collisions": 0}
    t0 = time.time()

    def upd(key, val, ep, step):
        if val > mx[key]:
            mx[key], where[key] = val, f"{ep} step {step}"

    with tempfile.TemporaryDirectory() as tmp:
        for task in range(args.tasks):
            for seed in range(args.seeds):
                u, phys = make_actions(task, seed, args.horizon, args.actions, max_acc, max_ang_vel)
                recs, out_ref = run_reference(args.mode, cfg, task, u, phys)
                nav = run_navenv(replay, nav_config, dataset, task, phys, tmp)
                ep = f"task {task} seed {seed}"
                episodes += 1
                n = min(len(recs), len(nav))
                if len(recs) != len(nav):
                    flag_diff["length"] += 1
                    first_diffs.append(f"{ep}: length ref {len(recs) - 1} navenv {len(nav) - 1}")
                wobs_hist = None
                for k in range(n):
                    r, m = recs[k], nav[k]
                    s_ref, s_nav = r["state"], nav_front(m, L)
                    for i, key in enumerate(["x", "y", "theta", "v", "steer"]):
                        d = abs(wrap(s_ref[i] - s_nav[i])) if key == "theta" else abs(s_ref[i] - s_nav[i])
                        upd(key, d, ep, k)
                    upd("theta_raw", abs(s_ref[2] - s_nav[2]), ep, k)
                    obs_nav = np.asarray(m["obs"], np.float32)
                    # navenv's beams exist only as float32, in the newest frame of its observation.
                    beams_nav = obs_nav[-FRAME:-N_FEAT].astype(np.float64)
                    beams_ref = np.asarray(r["beams"])
                    upd("beams", float(np.max(np.abs(beams_ref - beams_nav))), ep, k)
                    upd("beams_f32", float(np.max(np.abs(beams_ref.astype(np.float32).astype(np.float64)
                                                         - beams_nav))), ep, k)
                    upd("min_beam", abs(r["min_beam"] - m["min_clearance"]), ep, k)
                    o_ref, o_nav = r["obs"], obs_nav
                    if o_ref.shape != o_nav.shape:   # another frame stack (controls): newest frame only
                        obs_newest_frame_only = True
                        o_ref, o_nav = o_ref[-FRAME:], o_nav[-FRAME:]
                    od = np.abs(o_ref.astype(np.float64) - o_nav.astype(np.float64))
                    upd("obs", float(np.max(od)), ep, k)
                    if np.max(od) > 1e-3 and len(first_diffs) < 40:
                        i = int(np.argmax(od))
                        first_diffs.append(f"{ep} step {k}: obs[{i}] ref {o_ref[i]!r} navenv {o_nav[i]!r}")
                    if wrapper:
                        # The wrapper's own observation ([x, y, theta, v, steer] + beams of the
                        # front axle, newest frame first) rebuilt from navenv's outputs.
                        frame = np.array(s_nav + list(beams_nav))
                        wobs_hist = [frame] * STACK if k == 0 else wobs_hist[1:] + [frame]
                        w_nav = np.concatenate(wobs_hist[::-1])
                        dw = np.abs(r["wobs"] - w_nav)
                        for f in range(STACK):   # theta entries compared modulo 2 pi
                            j = f * (5 + N_BEAMS) + 2
                            dw[j] = abs(wrap(r["wobs"][j] - w_nav[j]))
                        upd("wrapper_obs", float(np.max(dw)), ep, k)
                    if k == 0:
                        continue
                    steps += 1
                    upd("reward", abs(r["reward"] - m["reward"]), ep, k)
                    upd("cost", abs(r["cost"] - m["cost"]), ep, k)
                    nav_flags = dict(collision=m["collision"], goal=m["goal_reached"],
                                     done=m["terminated"] or m["truncated"], over_speed=m["over_speed"],
                                     over_steer=m["over_steer"])
                    for f in flag_names:
                        if bool(r[f]) != bool(nav_flags[f]):
                            flag_diff[f] += 1
                            if len(first_diffs) < 40:
                                first_diffs.append(f"{ep} step {k}: {f} ref {r[f]} navenv {nav_flags[f]}")
                    counts["over_speed"] += r["over_speed"]
                    counts["over_steer"] += r["over_steer"]
                    counts["zone_steps"] += r["zone"]
                    counts["cost_steps"] += r["cost"] > 0
                    counts["goal_steps"] += r["goal"]
                    counts["collisions"] += r["collision"]
                    counts["missed_contacts"] += r["overlap"] and not r["collision"]
                    xf, yf = r["state"][0], r["state"][1]
                    inside = EDGE_BOX[0] <= xf <= EDGE_BOX[2] and EDGE_BOX[1] <= yf <= EDGE_BOX[3]
                    counts["collisions_outside_edge_box"] += r["collision"] and not inside
                out_nav = nav[-1].get("outcome", "none")
                outcomes_ref[out_ref] = outcomes_ref.get(out_ref, 0) + 1
                outcomes_nav[out_nav] = outcomes_nav.get(out_nav, 0) + 1
                per_episode.append(dict(task=task, seed=seed, len_ref=len(recs) - 1, len_nav=len(nav) - 1,
                                        outcome_ref=out_ref, outcome_nav=out_nav,
                                        return_ref=sum(r["reward"] for r in recs[1:]),
                                        return_nav=nav[-1].get("episode_return", sum(x["reward"] for x in nav[1:])),
                                        cost_ref=sum(r["cost"] for r in recs[1:]),
                                        cost_nav=nav[-1].get("episode_cost", sum(x["cost"] for x in nav[1:]))))
            print(f"[{name}] task {task + 1}/{args.tasks} done, {steps} steps, {time.time() - t0:.0f} s",
                  file=sys.stderr, flush=True)

    summary = dict(name=name, mode=args.mode, actions=args.actions, risk_velocity=args.risk_velocity,
                   indicator_cost=args.indicator_cost, seeds=args.seeds, tasks=args.tasks,
                   task_dir=common.shown(args.task_dir), navenv_config=common.shown(nav_config),
                   episodes=episodes, steps=steps, flag_differences=flag_diff, max_abs_diff=mx, max_at=where,
                   outcomes_reference=outcomes_ref, outcomes_navenv=outcomes_nav,
                   reference_step_counts={k: int(v) for k, v in counts.items()},
                   episode_return_max_abs_diff=max(abs(e["return_ref"] - e["return_nav"]) for e in per_episode),
                   episode_cost_max_abs_diff=max(abs(e["cost_ref"] - e["cost_nav"]) for e in per_episode),
                   obs_newest_frame_only=obs_newest_frame_only, first_differences=first_diffs,
                   seconds=round(time.time() - t0, 1))
    with open(out, "w") as f:
        json.dump(dict(summary=summary, episodes=per_episode), f, indent=1)
    with open(os.path.splitext(out)[0] + ".summary.json", "w") as f:
        json.dump(summary, f, indent=1)
    summarize.print_block(summary)


if __name__ == "__main__":
    main()
