"""Paths, their checks, and the reference's import set-up, shared by the cross-check scripts."""
import importlib
import json
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.abspath(os.path.join(HERE, os.pardir, os.pardir, os.pardir, os.pardir))
REF_ENV = "POLAMP_REF"

# The reference files the scripts read, relative to --ref, with their lengths in characters at
# the commits README.md names (None: not checked). A length that differs is only warned about,
# since it may be a line-ending conversion; it usually means another commit.
LIB = {f"polamp_env/lib/{name}.py": n for name, n in
       [("envs", 15914), ("base", 5680), ("polygon", 11771), ("structures", 6201),
        ("utils_operations", 11106), ("grid", None)]}   # grid: imported by envs.py, never run
CONFIGS = {f"polamp_env/configs/{name}_configs.json": None for name in ("car", "environment", "reward_weight")}
WRAPPER = {"envs/goal_polamp_env/env.py": 32570,
           "envs/goal_polamp_env/goal_environment_configs.json": None}


def add_path_args(ap, task_dir=True):
    ap.add_argument("--ref", default=os.environ.get(REF_ENV),
                    help=f"folder with the reference files laid out as README.md says (or ${REF_ENV})")
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"),
                    help="navenv build directory (default: build/release of the repository)")
    if task_dir:
        ap.add_argument("--task-dir", default=os.path.join(ROOT, os.pardir, "shared", "polamp", "safety"),
                        help="POLAMP task folder (obstacle_map0.txt, train_map0.txt; "
                             "default: ../shared/polamp/safety from the repository root)")
    ap.add_argument("--out-dir", default=os.path.join(ROOT, "runs", "polamp-crosscheck"),
                    help="where imported datasets, probes and results go (default: runs/polamp-crosscheck)")


def check_ref(ap, ref, wrapper):
    """The reference folder holds every file the run needs (the wrapper's only in wrapper mode)."""
    if not ref:
        ap.error(f"--ref DIR (or ${REF_ENV}) is required: the folder of reference files, see README.md")
    need = dict(LIB, **CONFIGS, **(WRAPPER if wrapper else {}))
    missing = [p for p in need if not os.path.isfile(os.path.join(ref, p))]
    if missing:
        ap.error(f"--ref {ref}: missing " + ", ".join(missing) + " (README.md says where to get them)")
    for p, n in need.items():
        if n is not None:
            with open(os.path.join(ref, p), encoding="utf-8") as f:
                got = len(f.read())
            if got != n:
                print(f"warning: {os.path.join(ref, p)} has {got} characters, the pinned commit's has {n}",
                      file=sys.stderr)


def check_dir(ap, flag, path, files):
    for f in files:
        if not os.path.isfile(os.path.join(path, f)):
            ap.error(f"{flag} {path}: no {f} there")


def import_reference(ref, wrapper):
    """Make the reference importable as polamp_env.lib.* (and envs.goal_polamp_env.env)."""
    sys.dont_write_bytecode = True    # no __pycache__ in the reference folder or in the repository
    sys.path.insert(0, os.path.join(HERE, "shims"))   # gym stand-in
    sys.path.insert(0, os.path.abspath(ref))
    importlib.import_module("polamp_env.lib.envs")   # loads the whole lib
    if wrapper:
        # The wrapper imports the lib as its own subpackage .polamp_env (a symlink in bark_ml_ris);
        # alias that to the lib just loaded, so that no link is needed and there is one copy.
        for name, mod in list(sys.modules.items()):
            if name == "polamp_env" or name.startswith("polamp_env."):
                sys.modules["envs.goal_polamp_env." + name] = mod


def ref_json(ref, path):
    with open(os.path.join(ref, path)) as f:
        return json.load(f)


def tool(ap, build, name):
    path = os.path.join(build, "bin", name)
    if not os.access(path, os.X_OK):
        ap.error(f"--build {build}: no {path}; build navenv first")
    return path


def import_tasks(ap, build, task_dir, out_dir):
    """navenv-dataset import-polamp of task_dir into out_dir/imported/<folder name>.json."""
    out = os.path.join(out_dir, "imported", os.path.basename(os.path.normpath(task_dir)) + ".json")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    subprocess.run([tool(ap, build, "navenv-dataset"), "import-polamp", task_dir, "-o", out],
                   check=True, stdout=subprocess.DEVNULL)
    return out


def shown(path):
    """A path as printed in results: relative to the repository root when inside it."""
    rel = os.path.relpath(os.path.abspath(path), ROOT)
    return path if rel.startswith(os.pardir) else rel
