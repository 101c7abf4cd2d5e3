"""Test helpers for the lattice: an exact box world and brute-force references."""

from __future__ import annotations

import enum
from dataclasses import dataclass

import numpy as np

from planner.core.geometry import Box


class FakeOccupancy(enum.Enum):
    FREE = "free"
    BLOCKED = "blocked"
    MIXED = "mixed"


@dataclass(frozen=True)
class FakeScene:
    dimensions: int
    bounds: Box


class BoxWorld:
    """Obstacles = closed boxes; occupancy is exact for FREE, BLOCKED when inside one box."""

    def __init__(self, bounds: Box, obstacles: list[Box]) -> None:
        self.scene = FakeScene(dimensions=bounds.dims, bounds=bounds)
        self.obstacles = obstacles
        self.calls = 0

    def box_occupancy(self, box: Box, *, radius: float = 0.0):
        self.calls += 1
        grown = box.grown(radius)
        if not any(o.intersects(grown) for o in self.obstacles):
            return FakeOccupancy.FREE
        if any(o.contains_box(box) for o in self.obstacles):
            return FakeOccupancy.BLOCKED
        return FakeOccupancy.MIXED


def random_world(rng: np.random.Generator, dims: int, n_obstacles: int = 4) -> BoxWorld:
    hi = np.array([16.0, 12.0, 8.0][:dims])
    bounds = Box.of(np.zeros(dims), hi)
    obs = []
    for _ in range(n_obstacles):
        lo = rng.uniform(0, 1, dims) * hi * 0.8
        size = rng.uniform(0.05, 0.35, dims) * hi
        obs.append(Box.of(lo, np.minimum(lo + size, hi)))
    return BoxWorld(bounds, obs)


def brute_adjacency(lattice, leaves: list[int]) -> dict[int, set[int]]:
    """Face adjacency over all leaf pairs via ``Box.shared_face`` (float boxes)."""
    adj: dict[int, set[int]] = {c: set() for c in leaves}
    boxes = [lattice.box(c) for c in leaves]
    for i, a in enumerate(leaves):
        for j in range(i + 1, len(leaves)):
            if boxes[i].shared_face(boxes[j]) is not None:
                adj[a].add(leaves[j])
                adj[leaves[j]].add(a)
    return adj


def brute_locate(lattice, point) -> int:
    hits = [c for c in lattice.leaves() if lattice.box(c).contains_point(point)]
    return min(hits)


def random_subdivisions(lattice, rng: np.random.Generator, count: int) -> None:
    """Split ``count`` random leaves (below max_depth), favouring mixed sizes."""
    done = 0
    while done < count:
        leaves = [c for c in lattice.leaves() if lattice.depth(c) < lattice.max_depth]
        if not leaves:
            return
        lattice.subdivide(leaves[int(rng.integers(len(leaves)))])
        done += 1


def code_scene(obstacles: list[Box], regions: dict[str, Box], *, bounds: Box):
    """A real ``planner.scene.Scene`` with box obstacles, built in code."""
    from planner.scene import BoxObstacle, PlannerOptions, Region, Scene, Spec

    return Scene(
        path="",
        name="lattice-test",
        description="",
        dimensions=bounds.dims,
        bounds=bounds,
        spec=Spec(formula="true", horizon=1),
        planner=PlannerOptions(),
        robots=(),
        regions=tuple(Region(name=k, box=v) for k, v in regions.items()),
        obstacles=tuple(BoxObstacle(index=i, box=b) for i, b in enumerate(obstacles)),
    )


def sampled_blocked(world, a: Box, b: Box, rng: np.random.Generator, n: int = 200) -> np.ndarray:
    """(n,) bool: exact float64 blocked flags of random segments a -> b (independent truth)."""
    p = rng.uniform(a.lo_arr, a.hi_arr, (n, a.dims))
    q = rng.uniform(b.lo_arr, b.hi_arr, (n, b.dims))
    corners = np.array([(x, y) for x in a.corners() for y in b.corners()])
    p = np.concatenate([p, corners[:, 0]])
    q = np.concatenate([q, corners[:, 1]])
    return np.asarray(world.segments_blocked_exact(p, q), dtype=bool)


def brute_adjacency_np(lattice, leaves: list[int]) -> dict[int, set[int]]:
    """``brute_adjacency`` vectorised (same float face rule as ``Box.shared_face``)."""
    lo = np.array([lattice.box(c).lo for c in leaves])
    hi = np.array([lattice.box(c).hi for c in leaves])
    ids = np.asarray(leaves)
    adj: dict[int, set[int]] = {c: set() for c in leaves}
    for s in range(0, len(leaves), 256):
        a_lo, a_hi = lo[s : s + 256, None], hi[s : s + 256, None]
        touch = (a_hi == lo[None]) | (hi[None] == a_lo)
        overlap = np.minimum(a_hi, hi[None]) - np.maximum(a_lo, lo[None]) > 0
        ok = (touch.sum(axis=2) == 1) & ((touch | overlap).all(axis=2))
        for i, j in zip(*np.nonzero(ok)):
            adj[int(ids[s + i])].add(int(ids[j]))
    return adj
