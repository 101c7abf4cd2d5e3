"""Measure the visibility labels (docs/visibility.md): cost per label by status, fast vs
paper, and the pool with 1 and 2 workers.

    .venv/bin/python docs/perf/visibility_bench.py [SCENE] [--pairs N] [--paper N] [--seed S]

Pairs: (free cell at depth 4, user region), drawn uniformly with the seed. Per-label times are
CPU time of this process (``time.process_time``); pool figures are wall time.
"""

from __future__ import annotations

import argparse
import collections
import statistics
import time
from itertools import product

import numpy as np

from planner.core.geometry import Box
from planner.scene import load_scene
from planner.visibility import label_pair, label_pairs
from planner.world import Occupancy, World


def depth_cells(world: World, depth: int, radius: float) -> list[Box]:
    b = world.scene.bounds
    n = 2**depth
    step = (b.hi_arr - b.lo_arr) / n
    out = []
    for idx in product(range(n), repeat=b.dims):
        lo = b.lo_arr + np.array(idx) * step
        box = Box.of(lo, lo + step)
        if world.box_occupancy(box, radius=radius) is Occupancy.FREE:
            out.append(box)
    return out


def table(rows: list[tuple[str, str, float, int]], title: str) -> None:
    by = collections.defaultdict(list)
    for status, proof, dt, tests in rows:
        by[status].append((dt, tests, proof))
    total = sum(r[2] for r in rows)
    print(
        f"\n{title}: {len(rows)} pairs, {total:.2f} s CPU, {1e3 * total / max(len(rows), 1):.2f} ms/label"
    )
    print("| status | count | share | median ms | mean ms | max ms | mean tests | proofs |")
    print("|---|---|---|---|---|---|---|---|")
    for status in ("FULL", "OCCLUDED", "PARTIAL", "UNKNOWN"):
        v = by.get(status, [])
        if not v:
            continue
        ts = [1e3 * x[0] for x in v]
        proofs = collections.Counter(x[2] for x in v).most_common()
        print(
            f"| {status} | {len(v)} | {100 * len(v) / len(rows):.1f} % | {statistics.median(ts):.2f} | "
            f"{statistics.mean(ts):.2f} | {max(ts):.1f} | {statistics.mean(x[1] for x in v):.1f} | "
            + ", ".join(f"{p} {c}" for p, c in proofs)
            + " |"
        )


def run(world, pairs, method, cap_s=float("inf"), **kw):
    rows, labels = [], []
    start = time.process_time()
    for a, b in pairs:
        if time.process_time() - start > cap_s:
            break
        t = time.process_time()
        lab = label_pair(world, a, b, method=method, **kw)
        rows.append((lab.status.value, lab.proof, time.process_time() - t, lab.tests))
        labels.append(lab)
    return rows, labels


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("scene", nargs="?", default="scenes/industrial_survey.toml")
    ap.add_argument("--pairs", type=int, default=2000)
    ap.add_argument("--paper", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--depth", type=int, default=4)
    ap.add_argument(
        "--paper-cap", type=float, default=120.0, help="CPU seconds for the paper method"
    )
    ap.add_argument(
        "--all",
        type=int,
        default=0,
        metavar="WORKERS",
        help="label every pair with the fast method on WORKERS processes, then stop",
    )
    ns = ap.parse_args()
    scene = load_scene(ns.scene)
    t = time.perf_counter()
    world = World(scene)
    radius = max((r.radius for r in scene.robots), default=0.0)
    cells = depth_cells(world, ns.depth, radius)
    regions = [r.box for r in scene.regions]
    print(
        f"{ns.scene}: {len(cells)} free cells at depth {ns.depth}, {len(regions)} regions, "
        f"{len(cells) * len(regions)} pairs in all (setup {time.perf_counter() - t:.1f} s)"
    )
    if ns.all:
        every = [(c, r) for c in cells for r in regions]
        t = time.perf_counter()
        labels = label_pairs(world, every, workers=ns.all)
        dt = time.perf_counter() - t
        counts = collections.Counter(lab.status.value for lab in labels)
        tests = sum(lab.tests for lab in labels)
        print(
            f"all {len(every)} pairs, fast, workers={ns.all}: {dt:.1f} s wall, "
            f"{len(every) / dt:.0f} labels/s, {tests} label tests"
        )
        for k in ("FULL", "OCCLUDED", "PARTIAL", "UNKNOWN"):
            print(f"  {k}: {counts.get(k, 0)} ({100 * counts.get(k, 0) / len(every):.2f} %)")
        return
    rng = np.random.default_rng(ns.seed)
    idx = rng.choice(
        len(cells) * len(regions), size=min(ns.pairs, len(cells) * len(regions)), replace=False
    )
    pairs = [(cells[i // len(regions)], regions[i % len(regions)]) for i in idx]
    label_pair(world, *pairs[0])  # build the per-world context outside the timings
    rows, fast = run(world, pairs, "fast")
    table(rows, "fast")
    sub = pairs[: ns.paper]
    rows_p, paper = run(world, sub, "paper", cap_s=ns.paper_cap)
    sub = sub[: len(paper)]
    table(
        rows_p, f"paper (first {len(paper)} of the same pairs, capped at {ns.paper_cap:.0f} s CPU)"
    )
    decided = ("FULL", "OCCLUDED", "PARTIAL")
    both = [
        (f.status.value, p.status.value)
        for f, p in zip(fast, paper)
        if f.status.value in decided and p.status.value in decided
    ]
    agree = sum(x == y for x, y in both)
    print(
        f"\nfast vs paper on the first {len(sub)} pairs: both decided {len(both)}, agree {agree}; "
        f"fast decided {sum(f.status.value in decided for f in fast[: len(sub)])}, "
        f"paper decided {sum(p.status.value in decided for p in paper)}"
    )
    for workers in (1, 2):
        t = time.perf_counter()
        got = label_pairs(world, pairs, workers=workers)
        dt = time.perf_counter() - t
        same = got == fast
        print(
            f"label_pairs(workers={workers}): {dt:.2f} s wall, {len(pairs) / dt:.0f} labels/s, "
            f"identical to label_pair: {same}"
        )


if __name__ == "__main__":
    main()
