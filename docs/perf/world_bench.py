"""Measure the World's query costs: FULL (hull) test, box occupancy, exact and batched segments.

Usage: .venv/bin/python docs/perf/world_bench.py [SCENE.toml] [--pairs N] [--segments N]

Without a scene file it uses scenes/industrial_survey.toml when present, else a stand-in built in
code (16 turbines on a 65 x 65 heightmap, 400 x 400 x 80 m). Prints one line per figure.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from planner.core.geometry import Box
from planner.scene import (
    HeightmapObstacle,
    PlannerOptions,
    Scene,
    Spec,
    TurbineObstacle,
    load_scene,
)
from planner.world import World
from planner.world.terrain import heightfield_of

DEFAULT = Path(__file__).resolve().parents[2] / "scenes" / "industrial_survey.toml"


def stand_in(seed: int = 0, n: int = 16, size: float = 400.0, grid: int = 65) -> Scene:
    """16 turbines (hub 40 m, rotor 20 m) on a rolling heightmap."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(0, 1, grid)
    gx, gy = np.meshgrid(xs, xs)
    h = 4 + 3 * np.sin(6 * gx + 1) * np.cos(5 * gy) + rng.uniform(0, 0.5, gx.shape)
    terrain = HeightmapObstacle(index=0, footprint=Box.of((0, 0), (size, size)), heights=h)
    hf = heightfield_of(terrain, 0.0)
    obs: list = [terrain]
    k = int(np.ceil(np.sqrt(n)))
    step = size / (k + 1)
    for m in range(n):
        x = step * (1 + m % k) + rng.uniform(-5, 5)
        y = step * (1 + m // k) + rng.uniform(-5, 5)
        z = hf.height_at_point(x, y) - 1.0
        obs.append(
            TurbineObstacle(
                index=m + 1,
                position=(x, y, z),
                hub_height=40.0,
                rotor_radius=20.0,
                tower_radius=2.0,
                yaw_deg=float(rng.uniform(0, 360)),
                rotor_deg=float(rng.uniform(0, 120)),
            )
        )
    return Scene(
        path="",
        name="wind-farm-stand-in",
        description="",
        dimensions=3,
        bounds=Box.of((0, 0, 0), (size, size, 80)),
        spec=Spec(formula="true", horizon=1),
        planner=PlannerOptions(),
        robots=(),
        regions=(),
        obstacles=tuple(obs),
    )


def _cpu(fn, reps):
    out = []
    for r in reps:
        t = time.process_time()
        fn(r)
        out.append(time.process_time() - t)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default=None)
    ap.add_argument("--pairs", type=int, default=2000)
    ap.add_argument("--segments", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ns = ap.parse_args()
    path = Path(ns.scene) if ns.scene else (DEFAULT if DEFAULT.exists() else None)
    scene = load_scene(path) if path else stand_in()
    print(f"scene: {path or 'stand-in (16 turbines on a heightmap, built in code)'}")
    t = time.perf_counter()
    w = World(scene)
    print(
        f"world build: {time.perf_counter() - t:.3f} s, {len(w.faces)} triangles, "
        f"{len(w.pieces)} convex pieces, {len(w.solids)} solids"
    )
    rng = np.random.default_rng(ns.seed)
    lo, hi = w.bounds.lo_arr, w.bounds.hi_arr
    dims = scene.dimensions
    div = 2**scene.planner.base_depth
    cell = (hi - lo) / div  # base lattice cells
    if dims == 2:
        cell[2], lo[2] = 1.0, 0.0

    def rand_cell():
        k = rng.integers(0, div, 3)
        k[2] = 0 if dims == 2 else k[2]
        c = Box.of(lo + k * cell, lo + (k + 1) * cell)
        return Box.of(c.lo[:dims], c.hi[:dims])

    regions = [r.box for r in scene.regions] or [rand_cell()]
    for name, pairs in (
        (
            f"random base-cell pairs (depth {scene.planner.base_depth})",
            [(rand_cell(), rand_cell()) for _ in range(ns.pairs)],
        ),
        (
            "base cell -> user region pairs",
            [(rand_cell(), regions[i % len(regions)]) for i in range(ns.pairs)],
        ),
    ):
        res: list[bool] = []
        times = _cpu(lambda ab, res=res: res.append(w.hull_free(*ab)), pairs)
        print(
            f"hull_free (FULL test), {len(pairs)} {name}: median "
            f"{1e6 * statistics.median(times):.0f} us, mean "
            f"{1e6 * statistics.fmean(times):.0f} us (CPU), free {np.mean(res):.2f}"
        )
    boxes = [rand_cell() for _ in range(ns.pairs)]
    times = _cpu(lambda b: w.box_occupancy(b, radius=0.2), boxes)
    print(
        f"box_occupancy: median {1e6 * statistics.median(times):.0f} us, "
        f"mean {1e6 * statistics.fmean(times):.0f} us"
    )
    n = ns.segments
    P = rng.uniform(lo, hi, (n, 3))[:, :dims]
    Q = rng.uniform(lo, hi, (n, 3))[:, :dims]
    w.segments_blocked(P[:1000], Q[:1000])  # warm up
    t = time.perf_counter()
    fast = w.segments_blocked(P, Q)
    dt = time.perf_counter() - t
    print(
        f"segments_blocked (embree + containment of misses): {n / dt / 1e6:.2f} M segments/s "
        f"wall ({n} uniform segments, {fast.mean():.2f} blocked)"
    )
    t = time.perf_counter()
    w._caster.occluded(P, Q - P)
    dt = time.perf_counter() - t
    print(f"  of which the embree cast alone: {n / dt / 1e6:.2f} M segments/s")
    m = 3000
    t = time.process_time()
    exact = np.array([w.segment_blocked(p, q) for p, q in zip(P[:m], Q[:m])])
    dt = time.process_time() - t
    print(
        f"segment_blocked (exact float64): {1e6 * dt / m:.0f} us per segment; "
        f"disagreements with segments_blocked: {int((exact != fast[:m]).sum())} / {m}"
    )
    t = time.process_time()
    for p, q in zip(P[:m], Q[:m]):
        w.verify_free(p, q) or w.verify_blocked(p, q)
    print(
        f"verify_free or verify_blocked: {1e6 * (time.process_time() - t) / m:.0f} us per segment"
    )


if __name__ == "__main__":
    main()
