"""Sealed faces: the optimistic problem drops a move across a face only when the slab one
max-depth cell thick on one side lies inside obstacles (checked by dense sampling), and keeps
every face a free max-depth cell touches."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.lattice import Lattice
from planner.refine.cellgraph import CellGraph, face_slab, touch
from planner.world import World
from tests.planner.world.scenes import box, make_scene

MAX_DEPTH = 4  # 16 x 16 x 16 grid over a 32 m cube: 2 m cells


@pytest.fixture(scope="module")
def lattice() -> Lattice:
    # a wall y in [14, 18] of four boxes around a slot x in [14, 18], z in [14, 18]
    world = World(
        make_scene(
            [
                box((-1, 14, -1), (14, 18, 33)),
                box((18, 14, -1), (33, 18, 33)),
                box((14, 14, -1), (18, 18, 14)),
                box((14, 14, 18), (18, 18, 33)),
            ],
            hi=(32, 32, 32),
        )
    )
    lat = Lattice(world, radii=[0.2], base_depth=0, max_depth=MAX_DEPTH, mixed_depth=0)
    for _ in range(3):  # three uniform levels: 4 m cells
        for c in list(lat.leaves()):
            if lat.depth(c) < 3:
                lat.subdivide(c)
    return lat


def _dense_inside(world: World, b: Box, n: int = 5) -> bool:
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(b.lo, b.hi)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return bool(world.contains(pts).all())


def _free_touching(lat: Lattice, a: int, b: int) -> bool:
    """Independent truth: some max-depth grid cell inside a, touching b, is free."""
    slab = face_slab(lat, a, b)
    assert slab is not None
    size = (np.asarray(lat.bounds.hi) - np.asarray(lat.bounds.lo)) / 2**MAX_DEPTH
    lo, hi = slab.lo_arr, slab.hi_arr
    counts = np.maximum(np.rint((hi - lo) / size).astype(int), 1)
    for idx in itertools.product(*(range(k) for k in counts)):
        c_lo = lo + np.asarray(idx) * size
        cell = Box.of(c_lo, c_lo + size)
        if lat.world.box_occupancy(cell, radius=0.2).name == "FREE":
            return True
    return False


def test_sealed_faces_are_inside_the_wall_and_slot_faces_stay(lattice: Lattice):
    graph = CellGraph(lattice, (0.2,))
    sealed = kept_mixed = 0
    for a in lattice.leaves():
        for b in lattice.neighbors(a):
            if b < a:
                continue
            assert touch(lattice, a, b)
            if graph.crossable(a, b):
                if not (lattice.is_free(a, 0.2) and lattice.is_free(b, 0.2)):
                    kept_mixed += 1
                continue
            sealed += 1
            slabs = [face_slab(lattice, a, b), face_slab(lattice, b, a)]
            assert any(_dense_inside(lattice.world, s) for s in slabs if s is not None)
            assert not (_free_touching(lattice, a, b) and _free_touching(lattice, b, a))
    assert sealed > 0 and kept_mixed > 0


def test_the_slot_face_is_crossable(lattice: Lattice):
    graph = CellGraph(lattice, (0.2,))
    centre = np.array([16.0, 16.0, 16.0])  # the slot's centre, on the wall's mid-plane
    cells = [c for c in lattice.leaves() if lattice.box(c).contains_point(centre)]
    pairs = [(a, b) for a in cells for b in lattice.neighbors(a) if b in cells]
    assert pairs and all(graph.crossable(a, b) for a, b in pairs)
