"""A box inside a union of convex pieces is BLOCKED (cut along the pieces' bounds), checked
against dense sampling; a box with any free part is not."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.world import Occupancy, World
from tests.planner.world.scenes import box, make_scene

B = Box.of


@pytest.fixture(scope="module")
def wall() -> World:
    # one wall x in [10, 12] built of three boxes that meet at y = 20 and z = 8
    return World(
        make_scene(
            [
                box((10, 0, 0), (12, 20, 30)),
                box((10, 20, 0), (12, 64, 8)),
                box((10, 20, 8), (12, 64, 30)),
            ]
        )
    )


def _dense_inside(world: World, b: Box, n: int = 6) -> bool:
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(b.lo, b.hi)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return bool(world.contains(pts).all())


@pytest.mark.parametrize(
    "b",
    [B((10.5, 15, 4), (11.5, 25, 12)), B((10, 0, 0), (12, 64, 30)), B((11, 19, 7), (11, 21, 9))],
)
def test_box_across_the_pieces_is_blocked(wall: World, b: Box):
    assert _dense_inside(wall, b)
    assert wall.box_occupancy(b) is Occupancy.BLOCKED


@pytest.mark.parametrize("b", [B((9, 15, 4), (11, 25, 12)), B((10.5, 15, 29), (11.5, 25, 31))])
def test_box_with_a_free_part_is_not_blocked(wall: World, b: Box):
    assert not _dense_inside(wall, b)
    assert wall.box_occupancy(b) is Occupancy.MIXED
