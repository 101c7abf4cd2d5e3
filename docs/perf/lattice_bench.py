"""Benchmark (not a test): label every (free depth-4 cell, user region) pair of a scene.

Usage:
    .venv/bin/python docs/perf/lattice_bench.py [SCENE] [--depth 4]
        [--workers 1 2] [--paper-cap-s 120] [--paper-sample 200] [--refine-sample N]
        [--json OUT]

Prints the lattice size, then for the fast method (every pair, once per worker count) and for
the paper method (a seeded random sample of the pairs, in-process, stopped at the time cap;
extrapolated to all pairs and marked as such) the counts per status, the UNKNOWN share and the
wall time. Each run uses a fresh ``LabelStore`` (no cache shared between runs).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from collections import Counter
from pathlib import Path

import numpy as np

from planner.lattice import LabelStore, Lattice
from planner.scene import load_scene
from planner.visibility import Status, label_pair
from planner.world import World

REPO = Path(__file__).resolve().parents[2]


def _counts(labels) -> dict[str, int]:
    c = Counter(lab.status.value for lab in labels)
    return {s.value: c.get(s.value, 0) for s in Status}


def _proofs(labels) -> dict[str, int]:
    return dict(Counter(lab.proof for lab in labels).most_common())


def run(args: argparse.Namespace) -> dict:
    t0 = time.perf_counter()
    scene = load_scene(args.scene)
    world = World(scene)
    t_world = time.perf_counter() - t0
    radii = sorted({r.radius for r in scene.robots}) or [0.0]
    radius = max(radii)
    t0 = time.perf_counter()
    lattice = Lattice(world, radii=radii, base_depth=args.depth, max_depth=args.depth)
    cells = [c for c in lattice.cells_at_depth(args.depth) if lattice.is_free(c, radius)]
    t_lattice = time.perf_counter() - t0
    regions = [r.box for r in scene.regions]
    pairs = [(c, box) for c in cells for box in regions]
    out: dict = {
        "scene": str(args.scene),
        "cpu_count": os.cpu_count(),
        "world_build_s": round(t_world, 3),
        "lattice_build_s": round(t_lattice, 3),
        "depth": args.depth,
        "cells_at_depth": len(lattice.cells_at_depth(args.depth)),
        "free_cells": len(cells),
        "regions": len(regions),
        "pairs": len(pairs),
        "runs": [],
    }
    print(json.dumps({k: v for k, v in out.items() if k != "runs"}), flush=True)
    reference = None
    for workers in args.workers:
        store = LabelStore(lattice, method="fast", workers=workers)
        load0 = os.getloadavg()[0]
        t0, c0 = time.perf_counter(), time.process_time()
        store.ensure(pairs)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        labels = [store.get(c, b) for c, b in pairs]
        store.close()
        if reference is None:
            reference = labels
        run_ = {
            "method": "fast",
            "workers": workers,
            "pairs_labelled": len(labels),
            "wall_s": round(wall, 3),
            "parent_cpu_s": round(cpu, 3),
            "loadavg_1min_before_after": [round(load0, 2), round(os.getloadavg()[0], 2)],
            "ms_per_pair": round(1000 * wall / max(1, len(labels)), 3),
            "counts": _counts(labels),
            "unknown_share": round(_counts(labels)["UNKNOWN"] / max(1, len(labels)), 4),
            "label_tests": store.label_tests,
            "proofs": _proofs(labels),
            "identical_to_first_run": labels == reference,
        }
        out["runs"].append(run_)
        print(json.dumps(run_), flush=True)
    if args.refine_sample > 0 and pairs:
        deeper = Lattice(world, radii=radii, base_depth=args.depth, max_depth=args.depth + 1)
        assert [c for c in deeper.cells_at_depth(args.depth) if deeper.is_free(c, radius)] == cells
        out["runs"].append(_refine_run(deeper, cells, regions, args.refine_sample))
        print(json.dumps(out["runs"][-1]), flush=True)
    if args.paper_cap_s > 0 and pairs:
        rng = np.random.default_rng(0)
        order = rng.permutation(len(pairs))[: args.paper_sample]
        labels, fast_same = [], []
        load0 = os.getloadavg()[0]
        t0 = time.perf_counter()
        for i in order:
            c, box = pairs[int(i)]
            labels.append(label_pair(world, lattice.box(c), box, method="paper", seed=0))
            if reference is not None:
                fast_same.append(reference[int(i)])
            if time.perf_counter() - t0 > args.paper_cap_s:
                break
        wall = time.perf_counter() - t0
        per = wall / len(labels)
        disagree = sum(
            1 for p, f in zip(labels, fast_same) if p.decided and f.decided and p.status != f.status
        )
        run_ = {
            "method": "paper",
            "workers": 1,
            "sampled": True,
            "pairs_labelled": len(labels),
            "wall_s": round(wall, 3),
            "loadavg_1min_before_after": [round(load0, 2), round(os.getloadavg()[0], 2)],
            "ms_per_pair": round(1000 * per, 3),
            "extrapolated_all_pairs_s_1_worker": round(per * len(pairs), 1),
            "counts": _counts(labels),
            "unknown_share": round(_counts(labels)["UNKNOWN"] / len(labels), 4),
            "fast_counts_same_sample": _counts(fast_same) if fast_same else None,
            "decided_disagreements_with_fast": disagree,
            "proofs": _proofs(labels),
        }
        out["runs"].append(run_)
        print(json.dumps(run_), flush=True)
    return out


def _refine_run(lattice, cells, regions, n: int) -> dict:
    """Algorithm 3 on a sample: label parents, refine each once, label the children."""
    rng = np.random.default_rng(1)
    sample = [int(c) for c in rng.choice(cells, min(n, len(cells)), replace=False)]
    store = LabelStore(lattice, method="fast", workers=1)
    t0 = time.perf_counter()
    store.ensure((c, box) for c in sample for box in regions)
    parents_s = time.perf_counter() - t0
    computed0 = store.computed
    kids = [k for c in sample for k in store.refine(c)]
    t0 = time.perf_counter()
    store.ensure((k, box) for k in kids for box in regions)
    children_s = time.perf_counter() - t0
    child_labels = [store.get(k, box) for k in kids for box in regions]
    return {
        "method": "fast",
        "refine": True,
        "parents": len(sample),
        "parent_pairs": len(sample) * len(regions),
        "parent_wall_s": round(parents_s, 3),
        "child_pairs": len(child_labels),
        "child_inherited": store.inherited,
        "child_computed": store.computed - computed0,
        "child_wall_s": round(children_s, 3),
        "child_counts": _counts(child_labels),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default=str(REPO / "scenes" / "industrial_survey.toml"))
    ap.add_argument("--depth", type=int, default=4)
    ap.add_argument("--workers", type=int, nargs="*", default=[1, 2])
    ap.add_argument("--paper-cap-s", type=float, default=120.0)
    ap.add_argument("--paper-sample", type=int, default=200)
    ap.add_argument("--refine-sample", type=int, default=0, help="Algorithm 3 on N parents")
    ap.add_argument("--json", default="")
    args = ap.parse_args()
    out = run(args)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2) + "\n")


if __name__ == "__main__":
    main()
