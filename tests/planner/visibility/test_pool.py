"""label_pairs over a process pool gives exactly the labels of one worker, in order."""

from __future__ import annotations

import numpy as np
import pytest

from planner.visibility import Status, label_pair, label_pairs
from planner.visibility.pool import MIN_POOL_PAIRS, LabelPool, resolve_workers
from tests.planner.visibility.worlds import B, world


@pytest.fixture(scope="module")
def scene_world():
    return world(
        [
            B([19.9, 0, 0], [20.1, 11.8, 20]),
            B([19.9, 12.2, 0], [20.1, 40, 20]),
            B([8, 20, 0], [12, 30, 14]),
        ]
    )


def _pairs(n: int, seed: int):
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        lo = rng.uniform([0, 0, 0], [36, 36, 16], (2, 3))
        size = rng.uniform(0.5, 4, (2, 3))
        out.append((B(lo[0], lo[0] + size[0]), B(lo[1], lo[1] + size[1])))
    return out


def test_two_workers_equal_one(scene_world):
    pairs = _pairs(MIN_POOL_PAIRS + 8, 3)
    one = label_pairs(scene_world, pairs, workers=1)
    two = label_pairs(scene_world, pairs, workers=2)
    assert one == two
    assert [label_pair(scene_world, a, b) for a, b in reversed(pairs)] == one[::-1]
    assert len({lab.status for lab in one}) >= 3


def test_two_paper_workers_equal_one(scene_world):
    method = "paper"
    pairs = _pairs(8, 4)
    one = label_pairs(scene_world, pairs, method=method, workers=1)
    with LabelPool(scene_world.scene, workers=2, method=method) as pool:
        two = pool.map(pairs)
    assert one == two
    # and equal to labelling each pair on its own, in any order
    assert [label_pair(scene_world, a, b, method=method) for a, b in reversed(pairs)] == one[::-1]
    assert len({lab.status for lab in one}) >= 2


def test_pool_is_reusable_and_keeps_order(scene_world):
    pairs = _pairs(10, 5)
    ref = label_pairs(scene_world, pairs, workers=1)
    with LabelPool(scene_world.scene, workers=2) as pool:
        assert pool.map(pairs) == ref
        assert pool.map(pairs[::-1]) == ref[::-1]
        assert pool.map([]) == []


def test_workers_argument():
    assert resolve_workers(3) == 3
    assert resolve_workers(0) >= 1
    with pytest.raises(ValueError):
        resolve_workers(-1)


def test_seed_changes_only_the_witnesses(scene_world):
    pairs = _pairs(12, 9)
    a = label_pairs(scene_world, pairs, workers=1, seed=0)
    b = label_pairs(scene_world, pairs, workers=1, seed=1)
    for x, y in zip(a, b):
        if Status.UNKNOWN not in (x.status, y.status):
            assert x.status == y.status
