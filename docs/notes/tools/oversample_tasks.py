#!/usr/bin/python3
"""Writes a copy of a dataset whose training split repeats its long tasks: a curriculum by
composition, since the env draws training tasks uniformly (spec section 5).

A task whose shortest path (docs/notes/tools/task_geometry.py --json) is at least --min-path metres is
written --repeat times, every other task once, in the input's order; maps, the validation split
and the other fields are kept. Tasks that task_geometry.py finds unreachable are kept once.

    docs/notes/tools/task_geometry.py --dataset runs/polamp12-train12k.json --split train --json > geom.json
    docs/notes/tools/oversample_tasks.py --dataset runs/polamp12-train12k.json --geometry geom.json \\
        --min-path 35 --repeat 2 -o runs/polamp12-train12k-long2.json
"""
import argparse
import json
import os
import sys


def oversample(dataset, per_task, min_path, repeat):
    """The dataset (a dict) with each training task of path_m >= min_path repeated `repeat` times."""
    train = dataset["splits"]["train"]
    if len(per_task) != len(train):
        raise ValueError(f"the geometry has {len(per_task)} tasks, the training split {len(train)}")
    out = []
    for i, (task, geo) in enumerate(zip(train, per_task)):
        if geo["task"] != i or geo["map"] != task["map"]:
            raise ValueError(f"geometry entry {i} is task {geo['task']} on map {geo['map']}, "
                             f"not task {i} on map {task['map']}")
        long = geo["path_m"] is not None and geo["path_m"] >= min_path
        out += [task] * (repeat if long else 1)
    result = dict(dataset)
    result["splits"] = dict(dataset["splits"], train=out)
    result["provenance"] = (f"{dataset.get('provenance', '')}; training tasks with a shortest path "
                            f">= {min_path:g} m repeated {repeat} times (docs/notes/tools/oversample_tasks.py)")
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--dataset", required=True, help="the input dataset (navenv JSON)")
    ap.add_argument("--geometry", required=True,
                    help="task_geometry.py --json of the dataset's training split")
    ap.add_argument("--min-path", type=float, default=35.0, help="metres (default 35)")
    ap.add_argument("--repeat", type=int, default=2, help="copies of a long task (default 2)")
    ap.add_argument("-o", "--out", required=True, help="the dataset to write")
    a = ap.parse_args(argv)
    if a.repeat < 1:
        ap.error("--repeat must be >= 1")
    try:
        with open(a.dataset) as f:
            dataset = json.load(f)
        with open(a.geometry) as f:
            geom = json.load(f)
        if geom["summary"]["split"] != "train":
            raise ValueError(f"{a.geometry}: is of the {geom['summary']['split']} split, not train")
        result = oversample(dataset, geom["per_task"], a.min_path, a.repeat)
    except (OSError, ValueError, KeyError) as e:
        sys.exit(f"oversample_tasks.py: {e}")
    tmp = a.out + ".tmp"
    with open(tmp, "w") as f:
        json.dump(result, f)
    os.replace(tmp, a.out)  # never a half-written dataset
    n_long = sum(g["path_m"] is not None and g["path_m"] >= a.min_path for g in geom["per_task"])
    print(f"{a.out}: {len(result['splits']['train'])} training tasks ({n_long} of "
          f"{len(dataset['splits']['train'])} at >= {a.min_path:g} m, each {a.repeat} times), "
          f"{len(result['splits'].get('val', []))} validation tasks")


if __name__ == "__main__":
    main()
