"""Benchmark (not a test): labels/s of the local process pool and of Ray tasks on one scene.

Usage:
    .venv/bin/python docs/perf/ray_bench.py [SCENE] [--depth 4] [--pairs 3000]
        [--workers 1 2] [--ray-address HOST:PORT] [--json OUT]

Labels a seeded sample of the (free depth-``depth`` cell, user region) pairs of the scene
(default: the industrial survey) in this process (CPU ms per label), then with ``LabelPool``
and with ``RayLabelPool`` for each worker count, checks that every label (status, proof, witnesses, test count) is the same, and prints
per run: the start-up time (pool or Ray), the first map (worker start and one World build per
worker included), the second map on the same pool (steady state: labels/s) and the serialised
payload (the scene once, one batch). Without ``--ray-address`` each Ray run starts
a local Ray with ``num_cpus`` = workers; with it, the runs use that cluster (all its CPUs).
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import time
from pathlib import Path

import numpy as np

from planner.lattice import Lattice
from planner.scene import load_scene
from planner.visibility import context, label_pair
from planner.visibility.pool import LabelPool, batches
from planner.visibility.ray_pool import RayLabelPool, RayRuntime
from planner.world import World

REPO = Path(__file__).resolve().parents[2]


def _pairs(scene, depth: int, n: int, seed: int = 0) -> list:
    world = World(scene)
    radius = max([r.radius for r in scene.robots] or [0.0])
    lattice = Lattice(world, radii=[radius], base_depth=depth, max_depth=depth)
    cells = [c for c in lattice.cells_at_depth(depth) if lattice.is_free(c, radius)]
    pairs = [(lattice.box(c), r.box) for c in cells for r in scene.regions]
    rng = np.random.default_rng(seed)
    pick = rng.choice(len(pairs), size=min(n, len(pairs)), replace=False)
    return [pairs[i] for i in sorted(pick)]


def _time(make, pairs) -> tuple[float, float, float, list]:
    """(pool start s, first map s incl. worker start and World builds, second map s, labels)."""
    t0 = time.perf_counter()
    pool = make()
    t1 = time.perf_counter()
    try:
        labels = pool.map(pairs)
        t2 = time.perf_counter()
        again = pool.map(pairs)
        t3 = time.perf_counter()
    finally:
        pool.close()
    assert again == labels
    return t1 - t0, t2 - t1, t3 - t2, labels


def run(args: argparse.Namespace) -> dict:
    scene = load_scene(args.scene)
    t0 = time.perf_counter()
    context(World(scene))  # what each worker process builds once
    world_s = time.perf_counter() - t0
    pairs = _pairs(scene, args.depth, args.pairs)
    print(f"{len(pairs)} pairs; World + Context build {world_s:.2f} s", flush=True)
    out: dict = {
        "world_build_s": world_s,
        "scene": str(args.scene),
        "pairs": len(pairs),
        "cpu_count": os.cpu_count(),
        "load_avg_start": os.getloadavg(),
        "scene_pickle_bytes": len(pickle.dumps(scene)),
        "rows": [],
    }
    world = World(scene)
    label_pair(world, *pairs[0])
    c0, t0 = time.process_time(), time.perf_counter()
    ref = [label_pair(world, a, b) for a, b in pairs]
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    out["rows"].append(
        {"engine": "in-process", "workers": 1, "wall_s": wall, "labels_per_s": len(pairs) / wall,
         "cpu_ms_per_label": 1e3 * cpu / len(pairs)}
    )
    print(out["rows"][-1], flush=True)
    for w in args.workers:
        size = len(pickle.dumps(batches(pairs, w)[0]))
        start, first, wall, labels = _time(lambda w=w: LabelPool(scene, workers=w), pairs)
        out["rows"].append(
            {"engine": "local pool", "workers": w, "start_s": start, "first_map_s": first,
             "wall_s": wall, "labels_per_s": len(pairs) / wall, "same": labels == ref,
             "batch_bytes": size}
        )
        print(out["rows"][-1], flush=True)
        t0 = time.perf_counter()
        with RayRuntime(address=args.ray_address, workers=w) as rt:
            up = time.perf_counter() - t0
            cpus = rt.cpus()
            start, first, wall, labels = _time(
                lambda w=w: RayLabelPool(scene, workers=w, address=args.ray_address), pairs
            )
        out["rows"].append(
            {"engine": "ray", "workers": cpus, "ray_start_s": up, "start_s": start,
             "first_map_s": first, "wall_s": wall, "labels_per_s": len(pairs) / wall, "same": labels == ref,
             "batch_bytes": len(pickle.dumps(batches(pairs, cpus)[0]))}
        )
        print(out["rows"][-1], flush=True)
    out["load_avg_end"] = os.getloadavg()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default=str(REPO / "scenes" / "industrial_survey.toml"))
    ap.add_argument("--depth", type=int, default=4)
    ap.add_argument("--pairs", type=int, default=3000)
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--ray-address", dest="ray_address", default="")
    ap.add_argument("--json", dest="json_out")
    args = ap.parse_args()
    out = run(args)
    if args.json_out:
        Path(args.json_out).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
