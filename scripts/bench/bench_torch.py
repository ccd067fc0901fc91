#!/usr/bin/python3
"""The C++ learner against the PyTorch learner (learners/ppo_torch.py) on the same config, one
JSON object on stdout (docs/performance.md, "PyTorch learner against the C++ learner").

1. update: update samples/s per epoch on synthetic rollouts of the real sizes (obs 49, 2 actions),
   navenv-agent-bench against the same loop through ppo_torch.Learner, for the config with each
   of SIZES (hidden x hidden networks: 64,256,512 by default); the two alternate, PAIRS times
   each, REPEATS updates per run. The C++ side also reports its FLOP rate and the measured peak.
2. end_to_end: env steps/s of whole training runs (median over a run's iterations, the first left
   out), navenv-train and ppo_torch.py each spawning its navenv-server, alternating, RUNS times.
3. to_90 (with --to90 CPP_RUN TORCH_RUN): the first checkpoint whose deterministic policy reached
   90 % SR on the validation split, from each run's val_curve.csv (scripts/figures/eval_checkpoints.py).

PyTorch runs with torch.set_num_threads(THREADS) (2: both cores) on the BLAS that
libblas.so.3 resolves to (reported: it must be OpenBLAS, not the reference BLAS); the C++ learner
with its config's update_threads (2). Ratios are C++ / PyTorch, medians of the paired runs.

--openblas native (the default) removes OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE from the PyTorch
processes' environment alone, so OpenBLAS picks its kernels for this CPU; a machine that sets them
(this project's VM sets Haswell) otherwise holds PyTorch to those. --openblas inherit keeps them.
The kernel OpenBLAS ran (openblas_get_corename) is reported either way.

Usage: scripts/bench/bench_torch.py [--build DIR] [--config agent/configs/ppo.json] [--dataset datasets/safety.json]
           [--pairs 3] [--repeats 5] [--sizes 64,256,512] [--steps 163840] [--runs 3] [--threads 2]
           [--to90 CPP_RUN TORCH_RUN] [--openblas native|inherit]
           [--skip-update] [--skip-end-to-end]
"""
import argparse
import csv
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir))  # scripts/navenv_tools.py
from navenv_tools import tool  # noqa: E402

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
PPO_TORCH = os.path.join(ROOT, "learners", "ppo_torch.py")


def run(cmd, env=None):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    if p.returncode != 0:
        sys.exit(f"bench_torch.py: {' '.join(cmd)} failed ({p.returncode}):\n{p.stderr}")
    return p.stdout


OPENBLAS_OVERRIDES = ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")


def torch_env(build, openblas):
    """The PyTorch processes' environment: the build's package on PYTHONPATH and, with
    openblas == "native", none of the variables that pin OpenBLAS's kernels."""
    env = dict(os.environ)
    if openblas == "native":
        for k in OPENBLAS_OVERRIDES:
            env.pop(k, None)
    env["PYTHONPATH"] = os.path.join(os.path.abspath(build), "python") + os.pathsep + env.get("PYTHONPATH", "")
    return env


def config_copy(config, tmp, name, **over):
    with open(config) as f:
        c = json.load(f)
    c.update(over)
    path = os.path.join(tmp, name)
    with open(path, "w") as f:
        json.dump(c, f)
    return path


# ---- the PyTorch side of the update benchmark (run in its own process) -----------------------

def torch_update_bench(config, repeats, threads, build):
    """navenv-agent-bench's loop through ppo_torch.Learner: synthetic rollouts of the real sizes,
    one warm-up update, then `repeats` timed ones."""
    sys.path.insert(0, os.path.join(build, "python"))
    sys.path.insert(0, os.path.dirname(PPO_TORCH))
    import numpy as np
    import torch
    import navenv.agent
    import ppo_torch
    torch.set_num_threads(threads)
    torch.manual_seed(1)
    cfg, _ = navenv.agent.load_config(config)
    cfg = navenv.agent.resolve_config(dict(cfg, total_steps=cfg["num_envs"] * cfg["rollout_steps"] * (repeats + 2)))
    obs_dim = 49
    learner = ppo_torch.Learner(torch, cfg, obs_dim, [-5.0, -0.2617994], [5.0, 0.2617994])
    rng = np.random.default_rng(1)
    N, T = cfg["num_envs"], cfg["rollout_steps"]
    sps, act_us = [], []
    for r in range(repeats + 1):
        t_act = 0.0
        for _ in range(T):
            obs = (5.0 * rng.random((N, obs_dim))).astype(np.float32)
            a = time.perf_counter()
            learner.act_step(obs)
            t_act += time.perf_counter() - a
            learner.record(rng.normal(size=N).astype(np.float32), rng.random(N).astype(np.float32),
                           rng.random(N) < 0.01, rng.random(N) < 0.004, obs)
        learner.bootstrap(obs)
        st = learner.update(5.0)
        if r > 0:
            sps.append(st["samples_per_second"])
            act_us.append(1e6 * t_act / T)
    return {"update_samples_per_s_median": statistics.median(sps), "act_all_envs_us_median": statistics.median(act_us),
            "runs": [round(x) for x in sps], "torch": torch.__version__, "threads": torch.get_num_threads(),
            "blas": blas_libraries(), "openblas_core": openblas_core(),
            "openblas_env": {k: os.environ.get(k) for k in OPENBLAS_OVERRIDES}}


def blas_libraries():
    return sorted({ln.split()[-1] for ln in open("/proc/self/maps") if "blas" in ln.lower()})


def openblas_core():
    """The kernel set the loaded OpenBLAS runs ("Haswell", "SkylakeX", "Zen", ...), or None."""
    import ctypes
    for lib in blas_libraries():
        if "openblas" in os.path.basename(lib):
            f = ctypes.CDLL(lib).openblas_get_corename
            f.restype = ctypes.c_char_p
            return f().decode()
    return None


# ---- the comparisons -------------------------------------------------------------------------

def update_bench(a, tmp):
    out = {}
    for h in (int(x) for x in a.sizes.split(",")):
        cfg = config_copy(a.config, tmp, f"h{h}.json", actor_hidden=[h, h], critic_hidden=[h, h])
        cpp, tor = [], []
        for _ in range(a.pairs):
            cpp.append(json.loads(run([tool(a.build, "navenv-agent-bench"), "--config", cfg,
                                       "--repeats", str(a.repeats)])))
            tor.append(json.loads(run([sys.executable, __file__, "--torch-update-bench", cfg, "--repeats",
                                       str(a.repeats), "--threads", str(a.threads), "--build", a.build],
                                      env=torch_env(a.build, a.openblas))))
        c = [x["update_samples_per_s_median"] for x in cpp]
        t = [x["update_samples_per_s_median"] for x in tor]
        peak = [x.get("peak_gflops_all_threads") for x in cpp]
        out[f"{h}x{h}"] = {
            "cpp_update_samples_per_s": statistics.median(c), "cpp_runs": [round(x) for x in c],
            "torch_update_samples_per_s": statistics.median(t), "torch_runs": [round(x) for x in t],
            "cpp_over_torch_paired_median": statistics.median(x / y for x, y in zip(c, t)),
            "cpp_kernel": cpp[0].get("kernel"), "cpp_update_threads": cpp[0].get("update_threads"),
            "cpp_update_gflops": statistics.median(x["update_gflops"] for x in cpp),
            "peak_gflops_all_threads": statistics.median(peak) if None not in peak else None,
            "cpp_fraction_of_peak": statistics.median(x["update_fraction_of_peak"] for x in cpp)
            if all("update_fraction_of_peak" in x for x in cpp) else None,
            **{f"cpp_fraction_of_{isa}_peak": statistics.median(x[f"update_fraction_of_{isa}_peak"] for x in cpp)
               for isa in ("avx2", "avx512") if all(f"update_fraction_of_{isa}_peak" in x for x in cpp)},
            **{f"peak_gflops_{isa}_update_threads": statistics.median(x[f"peak_gflops_{isa}_update_threads"]
                                                                        for x in cpp)
               for isa in ("avx2", "avx512") if all(f"peak_gflops_{isa}_update_threads" in x for x in cpp)},
            "torch_update_gflops": statistics.median(t) * cpp[0]["update_flops_per_sample"] / 1e9,
            "torch_blas": tor[0]["blas"], "torch_threads": tor[0]["threads"],
            "torch_openblas_core": tor[0]["openblas_core"], "torch_openblas_env": tor[0]["openblas_env"]}
    return out


def iteration_medians(run_dir):
    with open(os.path.join(run_dir, "metrics.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    rows = rows[1:] if len(rows) > 1 else rows  # the first iteration starts the processes
    med = lambda k: statistics.median(float(r[k]) for r in rows)  # noqa: E731
    return {"steps_per_s": med("steps_per_s"), "rollout_steps_per_s": med("rollout_steps_per_s"),
            "update_s": med("update_s"), "iterations": len(rows) + 1}


def end_to_end(a, tmp):
    cpp, tor = [], []
    for r in range(a.runs):
        out = os.path.join(tmp, f"cpp-{r}")
        run([tool(a.build, "navenv-train"), "--config", a.config, "--dataset", a.dataset, "--out", out,
             "--steps", str(a.steps), "--quiet"])
        cpp.append(iteration_medians(out))
        out = os.path.join(tmp, f"torch-{r}")
        run([sys.executable, PPO_TORCH, "--config", a.config, "--dataset", a.dataset, "--out", out, "--steps",
             str(a.steps), "--threads", str(a.threads), "--build", a.build, "--quiet"],
            env=torch_env(a.build, a.openblas))
        tor.append(iteration_medians(out))
    res = {}
    for k in ("steps_per_s", "rollout_steps_per_s", "update_s"):
        res[k] = {"cpp": statistics.median(x[k] for x in cpp), "torch": statistics.median(x[k] for x in tor),
                  "cpp_runs": [round(x[k], 3) for x in cpp], "torch_runs": [round(x[k], 3) for x in tor]}
    res["cpp_over_torch_steps_per_s_paired_median"] = statistics.median(
        c["steps_per_s"] / t["steps_per_s"] for c, t in zip(cpp, tor))
    res["cpp_over_torch_rollout_paired_median"] = statistics.median(
        c["rollout_steps_per_s"] / t["rollout_steps_per_s"] for c, t in zip(cpp, tor))
    res["iterations_per_run"] = cpp[0]["iterations"]
    return res


def first_90(run_dir):
    with open(os.path.join(run_dir, "val_curve.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        if float(r["success_rate"]) >= 90.0:
            return {"iteration": int(r["iteration"]), "env_steps": int(r["env_steps"]),
                    "wall_time_s": float(r["wall_time_s"]), "success_rate": float(r["success_rate"]),
                    "checkpoints_evaluated": len(rows)}
    return {"iteration": None, "checkpoints_evaluated": len(rows)}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default="build/release")
    ap.add_argument("--config", default="agent/configs/ppo.json")
    ap.add_argument("--dataset", default="datasets/safety.json")
    ap.add_argument("--pairs", type=int, default=3, help="alternating update-benchmark runs of each learner")
    ap.add_argument("--repeats", type=int, default=5, help="timed updates per update-benchmark run")
    ap.add_argument("--sizes", default="64,256,512", help="hidden widths of the update benchmark")
    ap.add_argument("--steps", type=int, default=163840, help="env steps per end-to-end training run")
    ap.add_argument("--runs", type=int, default=3, help="alternating end-to-end runs of each learner")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--to90", nargs=2, metavar=("CPP_RUN", "TORCH_RUN"))
    ap.add_argument("--openblas", choices=("native", "inherit"), default="native",
                    help="native (default): PyTorch without OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE, so OpenBLAS "
                    "picks this CPU's kernels; inherit: this environment's")
    ap.add_argument("--skip-update", action="store_true")
    ap.add_argument("--skip-end-to-end", action="store_true")
    ap.add_argument("--torch-update-bench", metavar="CONFIG", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.torch_update_bench:
        print(json.dumps(torch_update_bench(a.torch_update_bench, a.repeats, a.threads, a.build)))
        return
    blas = os.path.realpath("/usr/lib/x86_64-linux-gnu/libblas.so.3")
    out = {"benchmark": "scripts/bench/bench_torch.py", "command": " ".join(sys.argv),
           "machine": {"cpus": os.cpu_count(), "processor": platform.processor() or platform.machine(),
                       "load_avg_at_start": os.getloadavg()},
           "config": a.config, "dataset": a.dataset, "libblas.so.3": blas, "torch_threads": a.threads,
           "openblas": a.openblas}
    t0 = time.time()
    with tempfile.TemporaryDirectory(prefix="navenv-bench-torch-") as tmp:
        if not a.skip_update:
            out["update"] = update_bench(a, tmp)
        if not a.skip_end_to_end:
            out["end_to_end"] = end_to_end(a, tmp)
            out["end_to_end"]["steps_per_run"] = a.steps
    if a.to90:
        c, t = first_90(a.to90[0]), first_90(a.to90[1])
        out["to_90"] = {"cpp": dict(c, run=a.to90[0]), "torch": dict(t, run=a.to90[1])}
        if c["iteration"] and t["iteration"]:
            out["to_90"]["torch_over_cpp_wall_time"] = t["wall_time_s"] / c["wall_time_s"]
    out["machine"]["load_avg_at_end"] = os.getloadavg()
    out["seconds"] = round(time.time() - t0, 1)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
