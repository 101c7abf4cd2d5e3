"""LabelStore: Proposition 2 inheritance, witness carry-up, symmetric cell pairs, the pool."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.lattice import LabelStore, Lattice
from planner.visibility import Status, label_pair, verify_label
from planner.world import World
from tests.planner.lattice.fakes import code_scene, sampled_blocked

DECIDED = (Status.FULL, Status.OCCLUDED)


def _world(dims: int) -> World:
    if dims == 2:
        bounds = Box.of((0, 0), (32, 32))
        obstacles = [
            Box.of((14, 0), (16, 20)),  # wall
            Box.of((20, 24), (20.2, 32)),  # thin wall
            Box.of((4, 20), (8, 24)),
            Box.of((24, 8), (28, 12)),
        ]
        regions = {"R": Box.of((2, 2), (6, 6)), "G": Box.of((26, 26), (30, 30))}
    else:
        bounds = Box.of((0, 0, 0), (32, 32, 16))
        obstacles = [
            Box.of((14, 0, 0), (16, 20, 16)),
            Box.of((20, 24, 0), (20.2, 32, 10)),
            Box.of((4, 20, 0), (8, 24, 6)),
            Box.of((0, 0, 0), (32, 32, 1)),  # ground slab
        ]
        regions = {"R": Box.of((2, 2, 1), (6, 6, 4)), "G": Box.of((26, 26, 2), (30, 30, 5))}
    return World(code_scene(obstacles, regions, bounds=bounds))


def _check_against_sampling(world, a: Box, b: Box, label, rng) -> None:
    blocked = sampled_blocked(world, a, b, rng)
    if label.status is Status.FULL:
        assert not blocked.any(), f"FULL {a} -> {b} with a blocked sample"
    elif label.status is Status.OCCLUDED:
        assert blocked.all(), f"OCCLUDED {a} -> {b} with a free sample"
    elif label.status is Status.PARTIAL:
        assert verify_label(world, a, b, label=label)


@pytest.mark.parametrize("dims", [2, 3])
def test_children_inherit_and_fresh_labels_never_contradict(dims):
    world = _world(dims)
    lattice = Lattice(world, radii=[0.0], base_depth=2, max_depth=5)
    store = LabelStore(lattice, workers=1, budget=16)
    targets = [r.box for r in world.scene.regions]
    leaves = [c for c in lattice.leaves() if lattice.depth(c) == 2 and lattice.is_free(c)]
    store.ensure((c, t) for c in leaves for t in targets)
    statuses = {store.status(c, t) for c in leaves for t in targets}
    assert {Status.FULL, Status.OCCLUDED} <= statuses
    computed_tests = store.label_tests
    assert computed_tests == sum(store.get(c, t).tests for c in leaves for t in targets)
    rng = np.random.default_rng(1)
    checked = {Status.FULL: 0, Status.OCCLUDED: 0}
    # a sample of parents: every kind of (FULL, OCCLUDED, undecided) status combination
    by_kind: dict[tuple, list[int]] = {}
    for c in leaves:
        by_kind.setdefault(tuple(store.status(c, t) for t in targets), []).append(c)
    sample = [c for group in by_kind.values() for c in group[: 4 - dims]]
    for c in sample:
        kids = store.refine(c)
        grandkids = store.refine(kids[0])
        cells = kids[1:] + grandkids
        before = store.computed
        store.ensure((k, t) for k in cells for t in targets)
        for t in targets:
            parent = store.get(c, t)
            for k in cells:
                label = store.get(k, t)
                if parent.status in DECIDED:
                    assert label.status is parent.status and label.proof == "inherited"
                    assert label.tests == 0
                    fresh = label_pair(world, lattice.box(k), t, budget=16)
                    assert fresh.status in (parent.status, Status.UNKNOWN)
                    if checked[parent.status] < 25:
                        _check_against_sampling(world, lattice.box(k), t, label, rng)
                        checked[parent.status] += 1
                else:
                    assert label.proof != "inherited"
        n_undecided = sum(store.status(c, t) not in DECIDED for t in targets)
        assert store.computed - before == n_undecided * len(cells)
    assert checked[Status.FULL] > 0 and checked[Status.OCCLUDED] > 0
    assert store.label_tests >= computed_tests
    assert store.inherited > 0


def test_cell_pairs_are_symmetric_and_inherit_from_ancestor_pairs():
    world = _world(2)
    lattice = Lattice(world, radii=[0.0], base_depth=3, max_depth=6)
    store = LabelStore(lattice, workers=1)
    free = [c for c in lattice.free_leaves() if lattice.depth(c) < lattice.max_depth]
    rng = np.random.default_rng(2)
    pairs = {tuple(sorted(map(int, rng.choice(free, 2, replace=False)))) for _ in range(60)}
    store.ensure((b, a) for a, b in pairs)  # requested high -> low
    assert len(store) == len(pairs)
    store.ensure(pairs)  # the reverse orientation is already there
    assert store.computed == len(pairs)
    partial = 0
    for a, b in pairs:
        ab, ba = store.get(a, b), store.get(b, a)
        assert ab.status is ba.status and ab.proof == ba.proof
        if ab.status is Status.PARTIAL:
            partial += 1
            assert ab.free_segment == ba.free_segment[::-1]
            assert ab.blocked_segment == ba.blocked_segment[::-1]
            assert verify_label(world, lattice.box(a), lattice.box(b), label=ab)
            assert verify_label(world, lattice.box(b), lattice.box(a), label=ba)
    assert partial > 0
    assert len(list(store.items())) == len(store)
    a, b = next(iter(pairs))
    assert store.get(np.int64(b), np.int64(a)) == store.get(b, a)
    decided = [(a, b) for a, b in pairs if store.status(a, b) in DECIDED][:6]
    assert decided
    for a, b in decided:
        ka = store.refine(a) if lattice.is_leaf(a) else list(lattice.children(a))
        kb = store.refine(b) if lattice.is_leaf(b) else list(lattice.children(b))
        sub = [(x, y) for x in ka[:2] for y in kb[:2]] + [(ka[3], b), (a, kb[3])]
        store.ensure(sub)
        for x, y in sub:
            label = store.get(y, x)
            assert label.status is store.status(a, b) and label.proof == "inherited"
            fresh = label_pair(world, lattice.box(x), lattice.box(y))
            assert fresh.status in (label.status, Status.UNKNOWN)


def test_parent_labels_carry_up_from_children():
    world = _world(2)
    lattice = Lattice(world, radii=[0.0], base_depth=2, max_depth=6)
    targets = [r.box for r in world.scene.regions]
    parents = [c for c in lattice.leaves() if lattice.depth(c) == 2]
    kids = {c: lattice.subdivide(c) for c in parents}
    store = LabelStore(lattice, workers=1)
    store.ensure((k, t) for c in parents for k in kids[c] for t in targets)
    before = store.computed
    store.ensure((c, t) for c in parents for t in targets)
    carried = [(c, t) for c in parents for t in targets if store.get(c, t).proof == "children"]
    assert store.carried == len(carried) > 0
    assert store.computed - before == len(parents) * len(targets) - len(carried)
    rng = np.random.default_rng(3)
    seen = set()
    for c, t in carried:
        label = store.get(c, t)
        seen.add(label.status)
        fresh = label_pair(world, lattice.box(c), t)
        assert fresh.status in (label.status, Status.UNKNOWN)
        _check_against_sampling(world, lattice.box(c), t, label, rng)
        child = [store.get(k, t).status for k in kids[c]]
        if label.status in DECIDED:
            assert set(child) == {label.status}
        else:
            assert Status.PARTIAL in child or {Status.FULL, Status.OCCLUDED} <= set(child)
    assert Status.PARTIAL in seen


def test_workers_give_identical_labels_and_the_pool_persists():
    world = _world(2)
    lattice = Lattice(world, radii=[0.0], base_depth=3, max_depth=4)
    targets = [r.box for r in world.scene.regions]
    cells = lattice.free_leaves()[::2][:20]
    requests = [(c, t) for c in cells for t in targets]
    one = LabelStore(lattice, workers=1, budget=16)
    one.ensure(requests)
    assert len({one.status(c, t) for c, t in requests}) >= 3
    with LabelStore(lattice, workers=2, budget=16, pool_after_s=0.0) as two:
        two.ensure(requests[:20])
        pool = two._pool
        assert pool is not None
        two.ensure(requests[20:])
        assert two._pool is pool, "the pool lives across ensure() calls"
        assert [two.get(c, t) for c, t in requests] == [one.get(c, t) for c, t in requests]
        assert two.label_tests == one.label_tests
        assert two.label_time_s > 0
    assert two._pool is None


def test_a_local_pool_waits_for_enough_labelling_work():
    """Below ``pool_after_s`` of labelling, labels are computed in-process: no pool, the same
    labels as one worker."""
    world = _world(2)
    lattice = Lattice(world, radii=[0.0], base_depth=3, max_depth=4)
    requests = [(c, r.box) for c in lattice.free_leaves()[:12] for r in world.scene.regions]
    one = LabelStore(lattice, workers=1, budget=16)
    one.ensure(requests)
    with LabelStore(lattice, workers=2, budget=16, pool_after_s=1e9) as two:
        two.ensure(requests)
        assert two._pool is None
        assert [two.get(c, t) for c, t in requests] == [one.get(c, t) for c, t in requests]


def test_bad_targets_are_rejected():
    world = _world(2)
    lattice = Lattice(world, radii=[0.0], base_depth=1, max_depth=2)
    store = LabelStore(lattice, workers=1)
    with pytest.raises(ValueError):
        store.ensure([(1, Box.of((0, 0, 0), (1, 1, 1)))])
    with pytest.raises(TypeError):
        store.ensure([(1, "R")])
    with pytest.raises(ValueError):
        LabelStore(lattice, method="exact")
    assert store.get(1, 2) is None and store.get(1, world.scene.regions[0].box) is None


@pytest.mark.parametrize("dims", [2, 3])
def test_need_full_defers_exactly_the_non_full_pairs(dims):
    """need="full" answers FULL exactly where Algorithm 1 does (and OCCLUDED where one convex
    piece proves it, as Algorithm 1 also does); "any" later completes the rest."""
    world = _world(dims)
    lattice = Lattice(world, radii=[0.0], base_depth=2, max_depth=4)
    targets = [r.box for r in world.scene.regions]
    cells = [c for c in lattice.leaves() if lattice.is_free(c)]
    pairs = [(c, t) for c in cells for t in targets]
    lazy = LabelStore(lattice, workers=1, budget=16)
    lazy.ensure(pairs, need="full")
    assert lazy.label_tests >= len(pairs)  # a hull test each, the occluder test where not FULL
    for c, t in pairs:
        truth = label_pair(world, lattice.box(c), t, budget=16).status
        assert (lazy.status(c, t) is Status.FULL) == (truth is Status.FULL)
        if lazy.status(c, t) is Status.OCCLUDED:
            assert truth is Status.OCCLUDED
        else:
            assert lazy.is_deferred(c, t) == (truth is not Status.FULL)
    lazy.ensure(pairs)  # need="any": deferred labels are replaced by full ones
    eager = LabelStore(lattice, workers=1, budget=16)
    eager.ensure(pairs)
    assert not any(lazy.is_deferred(c, t) for c, t in pairs)
    assert [lazy.status(c, t) for c, t in pairs] == [eager.status(c, t) for c, t in pairs]


def test_lazy_mixed_cells_stay_whole_until_refined():
    world = _world(3)
    eager = Lattice(world, radii=[0.2], base_depth=2, max_depth=4)
    lazy = Lattice(world, radii=[0.2], base_depth=2, max_depth=4, mixed_depth=2)
    assert lazy.leaf_count == 4**3 < eager.leaf_count
    mixed = [c for c in lazy.leaves() if not lazy.is_free(c, 0.2) and not lazy.is_blocked(c)]
    assert mixed
    children = lazy.subdivide(mixed[0])
    assert len(children) == 8 and all(lazy.depth(k) == 3 for k in children)
    with pytest.raises(ValueError):
        Lattice(world, radii=[0.2], base_depth=2, max_depth=4, mixed_depth=5)
