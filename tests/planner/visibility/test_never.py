"""``never_full`` (the vertex lemma) against dense sampling: when it says no sub-box of a cell
can be FULL for a target, every sampled point of the cell has a blocked segment to the target,
and no sampled sub-box passes the hull test; it also says "proven" where it should."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.visibility import context
from planner.visibility.never import never_full
from planner.world import World
from tests.planner.world.scenes import box, make_scene

B = Box.of


@pytest.fixture(scope="module")
def slot_world() -> World:
    # a wall y in [30, 34] with a 2 m x 2 m slot at x in [31, 33], z in [10, 12]
    return World(
        make_scene(
            [
                box((-1, 30, -1), (31, 34, 65)),
                box((33, 30, -1), (65, 34, 65)),
                box((31, 30, -1), (33, 34, 10)),
                box((31, 30, 12), (33, 34, 65)),
            ]
        )
    )


TARGET = B((16, 48, 0), (48, 56, 4))  # wide: no point south of the wall sees all of it


def _sub_boxes(cell: Box, rng: np.random.Generator, n: int) -> list[Box]:
    lo, hi = cell.lo_arr, cell.hi_arr
    out = []
    for _ in range(n):
        a, b = rng.uniform(lo, hi), rng.uniform(lo, hi)
        out.append(B(np.minimum(a, b), np.maximum(a, b)))
    return out


def _some_blocked_segment(world: World, p: np.ndarray, target: Box, grid: int = 5) -> bool:
    axes = [np.linspace(a, b, grid) for a, b in zip(target.lo, target.hi)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return any(world.segment_blocked(p, t) for t in pts)


@pytest.mark.parametrize(
    "cell",
    [
        B((0, 0, 0), (28, 28, 64)),  # the south-west side (the west wall blocks all of it)
        B((30, 20, 8), (34, 29, 14)),  # right in front of the slot
        B((0, 0, 0), (16, 16, 16)),
    ],
)
def test_south_of_the_wall_is_never_full_and_sampling_agrees(slot_world: World, cell: Box):
    ctx = context(slot_world)
    assert never_full(ctx, cell, TARGET)
    rng = np.random.default_rng(7)
    for p in rng.uniform(cell.lo_arr, cell.hi_arr, size=(40, 3)):
        assert _some_blocked_segment(slot_world, p, TARGET)
    for sub in _sub_boxes(cell, rng, 40):
        assert not slot_world.hull_free(sub, TARGET)


def test_north_of_the_wall_a_sub_box_can_be_full(slot_world: World):
    ctx = context(slot_world)
    cell = B((16, 36, 8), (48, 46, 16))
    assert slot_world.hull_free(B((30, 40, 10), (31, 41, 11)), TARGET)  # a FULL sub-box
    assert not never_full(ctx, cell, TARGET)


def test_a_narrow_target_seen_through_the_slot_is_not_pruned(slot_world: World):
    ctx = context(slot_world)
    narrow = B((31.8, 48, 10.8), (32.2, 48.4, 11.2))
    cell = B((30, 20, 8), (34, 28, 14))
    # the point in line with the slot sees all of the narrow target: FULL sub-boxes exist
    assert slot_world.hull_free(B((31.9, 25, 10.9), (32.1, 25.2, 11.1)), narrow)
    assert not never_full(ctx, cell, narrow)


def test_random_walls_never_claim_a_full_sub_box():
    rng = np.random.default_rng(3)
    claims = 0
    for _ in range(25):
        obstacles = []
        for _ in range(4):
            lo = rng.uniform(0, 56, 3)
            obstacles.append(box(lo, lo + rng.uniform(2, 16, 3)))
        world = World(make_scene(obstacles))
        ctx = context(world)
        for _ in range(8):
            lo = rng.uniform(0, 56, 3)
            cell = B(lo, lo + rng.uniform(1, 8, 3))
            tl = rng.uniform(0, 60, 3)
            target = B(tl, tl + rng.uniform(0.5, 4, 3))
            if not never_full(ctx, cell, target):
                continue
            claims += 1
            for p in rng.uniform(cell.lo_arr, cell.hi_arr, size=(6, 3)):
                assert _some_blocked_segment(world, p, target, grid=3)
            for sub in _sub_boxes(cell, rng, 6):
                assert not world.hull_free(sub, target)
    assert claims >= 10  # the test exercises the proof, not only its refusals


def test_terrain_and_turbines_claims_hold_and_the_terrain_skip_changes_nothing():
    """On rolling terrain with turbines: every claim is confirmed by sampling, and skipping
    the terrain columns when the cone box lies above every column top (``terrain_top``)
    gives the same answers as always building them."""
    import copy

    from tests.planner.world.scenes import wind_farm

    world = World(wind_farm(4, seed=2, size=64.0, grid=17))
    ctx = context(world)
    always = copy.copy(ctx)
    always.terrain_top = np.inf  # never skip the terrain columns
    rng = np.random.default_rng(5)
    claims = skipped = 0
    for _ in range(120):
        lo = rng.uniform(0, 56, 3) * np.array([1.0, 1.0, 0.5])
        cell = B(lo, lo + rng.uniform(1, 10, 3))
        tl = rng.uniform(0, 60, 3) * np.array([1.0, 1.0, 0.5])
        target = B(tl, tl + rng.uniform(0.5, 4, 3))
        got = never_full(ctx, cell, target)
        assert got == never_full(always, cell, target)
        skipped += float(min(cell.hi[2], target.lo[2])) > ctx.terrain_top
        if got:
            claims += 1
            for p in rng.uniform(cell.lo_arr, cell.hi_arr, size=(4, 3)):
                assert _some_blocked_segment(world, p, target, grid=3)
            for sub in _sub_boxes(cell, rng, 4):
                assert not world.hull_free(sub, target)
    assert claims >= 5 and skipped >= 5
