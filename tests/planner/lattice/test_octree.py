"""Lattice: partition, incremental face adjacency, point location, occupancy splitting."""

from __future__ import annotations

from itertools import product

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.core.geometry import Box
from planner.lattice import Lattice
from tests.planner.lattice.fakes import (
    BoxWorld,
    brute_adjacency,
    brute_locate,
    random_subdivisions,
    random_world,
)


def _volume(box: Box) -> float:
    return float(np.prod(box.size))


def _assert_partition(lattice: Lattice) -> None:
    leaves = lattice.leaves()
    total = sum(_volume(lattice.box(c)) for c in leaves)
    assert total == pytest.approx(_volume(lattice.bounds), rel=1e-12)
    lo = np.array([lattice.box(c).lo for c in leaves])
    hi = np.array([lattice.box(c).hi for c in leaves])
    for i in range(len(leaves)):
        overlap = np.all((lo[i] < hi) & (lo < hi[i]), axis=1)
        overlap[i] = False
        assert not overlap.any(), f"leaf {leaves[i]} overlaps {np.flatnonzero(overlap)}"
    assert np.all(lo >= np.array(lattice.bounds.lo)) and np.all(hi <= np.array(lattice.bounds.hi))


def _assert_adjacency(lattice: Lattice) -> None:
    leaves = lattice.leaves()
    ref = brute_adjacency(lattice, leaves)
    for c in leaves:
        got = lattice.neighbors(c)
        assert got == frozenset(ref[c]), f"cell {c}: {sorted(got)} != {sorted(ref[c])}"
        for n in got:
            assert c in lattice.neighbors(n)


@pytest.mark.parametrize("dims", [2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_random_subdivisions_keep_partition_and_adjacency(dims, seed):
    rng = np.random.default_rng(seed)
    world = random_world(rng, dims)
    lattice = Lattice(world, radii=[], base_depth=1, max_depth=6)
    random_subdivisions(lattice, rng, 60 if dims == 3 else 120)
    depths = {lattice.depth(c) for c in lattice.leaves()}
    assert len(depths) >= 3, "the test must mix cell sizes"
    _assert_partition(lattice)
    _assert_adjacency(lattice)
    n_splits = sum(1 for c in lattice if not lattice.is_leaf(c.id))
    assert lattice.nodes_processed == 1 + n_splits * 2**dims == len(lattice)


@pytest.mark.parametrize("dims", [2, 3])
def test_occupancy_split_matches_world(dims):
    rng = np.random.default_rng(10 + dims)
    world = random_world(rng, dims, n_obstacles=3)
    radii = [0.0, 0.3]
    lattice = Lattice(world, radii=radii, base_depth=2, max_depth=4 if dims == 3 else 6)
    _assert_partition(lattice)
    _assert_adjacency(lattice)
    assert min(lattice.depth(c) for c in lattice.leaves()) >= 2
    for c in lattice.leaves():
        box = lattice.box(c)
        kinds = {world.box_occupancy(box, radius=r).value for r in radii}
        if lattice.depth(c) < lattice.max_depth:
            assert len(kinds) == 1 and "mixed" not in kinds, f"leaf {c} should have been split"
        for r in [*radii, 0.7]:
            assert lattice.is_free(c, r) == (world.box_occupancy(box, radius=r).value == "free")
        assert lattice.is_blocked(c) == (world.box_occupancy(box).value == "blocked")
    # every split cell was needed: some radius saw it MIXED (or radii disagreed)
    for c in lattice:
        if not lattice.is_leaf(c.id) and c.depth >= 2:
            kinds = {world.box_occupancy(c.box, radius=r).value for r in radii}
            assert "mixed" in kinds or len(kinds) > 1


def test_free_neighbors_and_cache():
    world = BoxWorld(Box.of((0, 0), (8, 8)), [Box.of((3, 3), (5, 5))])
    lattice = Lattice(world, radii=[0.0], base_depth=3, max_depth=3)
    for c in lattice.leaves():
        lattice.is_free(c, 0.0)
    calls = world.calls
    assert calls <= 64
    for c in lattice.leaves():
        lattice.is_free(c, 0.0)
    assert world.calls == calls, "occupancy is cached per radius"
    c = lattice.locate((2.5, 4.5))  # cell [2,3]x[4,5], touching the obstacle
    assert lattice.box(c) == Box.of((2, 4), (3, 5))
    free = lattice.free_neighbors(c, 0.0)
    assert not lattice.is_free(c)  # closed sets: touching is not free
    # [2,3]x[5,6] touches the obstacle corner (3, 5); [2,3]x[3,4] its edge
    assert {lattice.box(n) for n in free} == {Box.of((1, 4), (2, 5))}
    # radius 1.2 grows cell [1,2]x[4,5] into the obstacle
    assert lattice.free_neighbors(c, 1.2) == frozenset()
    before = world.calls
    assert lattice.free_neighbors(c, 1.2) == frozenset()
    assert world.calls == before
    obstacle_cell = lattice.locate((3.5, 3.5))
    assert lattice.is_blocked(obstacle_cell) and not lattice.is_free(obstacle_cell)


def test_children_inherit_free_and_blocked_without_queries():
    world = BoxWorld(Box.of((0, 0), (8, 8)), [Box.of((0, 0), (4, 4))])
    lattice = Lattice(world, radii=[0.0], base_depth=1, max_depth=4)
    free = lattice.locate((6, 6))
    blocked = lattice.locate((1, 1))
    before = world.calls
    kids = lattice.subdivide(free) + lattice.subdivide(blocked)
    assert all(lattice.is_free(k) for k in kids[:4])
    assert all(lattice.is_blocked(k) for k in kids[4:])
    assert world.calls == before


@pytest.mark.parametrize("dims", [2, 3])
def test_locate_agrees_with_brute_force(dims):
    rng = np.random.default_rng(3 + dims)
    world = random_world(rng, dims)
    lattice = Lattice(world, radii=[], base_depth=1, max_depth=5)
    random_subdivisions(lattice, rng, 40)
    hi = np.array(lattice.bounds.hi)
    pts = list(rng.uniform(0, 1, (150, dims)) * hi)
    # points on cell faces, edges and corners (ties -> lowest id)
    for c in rng.choice(lattice.leaves(), 30):
        pts.extend(lattice.box(int(c)).corners())
        b = lattice.box(int(c))
        pts.append(np.where(rng.uniform(size=dims) < 0.5, b.lo_arr, b.center))
    pts.extend(np.array(list(product(*zip(lattice.bounds.lo, lattice.bounds.hi)))))
    for p in pts:
        assert lattice.locate(p) == brute_locate(lattice, p), p
    with pytest.raises(ValueError):
        lattice.locate(hi + 0.1)
    with pytest.raises(ValueError):
        lattice.locate(hi[:-1])


def test_tree_queries_and_errors():
    world = BoxWorld(Box.of((0, 0, 0), (4, 4, 2)), [])
    lattice = Lattice(world, radii=[0.0], base_depth=1, max_depth=3)
    assert lattice.leaf_count == 8 and lattice.nodes_processed == 9
    leaf = lattice.leaves()[3]
    kids = lattice.subdivide(leaf)
    assert lattice.children(leaf) == tuple(kids)
    assert [lattice.box(k) for k in kids] == lattice.box(leaf).split()
    g = lattice.subdivide(kids[5])[2]
    assert lattice.ancestors(g) == [kids[5], leaf, 0]
    assert lattice.path_of(g) == [0, leaf, kids[5], g]
    assert lattice.depth(g) == 3 and lattice.cell(g).parent == kids[5]
    assert lattice.is_ancestor(leaf, g) and not lattice.is_ancestor(kids[0], g)
    assert set(lattice.leaves_under(leaf)) == (set(kids) - {kids[5]}) | set(
        lattice.children(kids[5])
    )
    assert lattice.cells_at_depth(1) == list(range(1, 9))
    assert leaf not in lattice.cells_at_depth(1, leaves_only=True)
    with pytest.raises(ValueError):
        lattice.subdivide(leaf)  # not a leaf
    with pytest.raises(ValueError):
        lattice.subdivide(g)  # at max_depth
    with pytest.raises(ValueError):
        lattice.neighbors(leaf)
    with pytest.raises(ValueError):
        Lattice(world, radii=[0.0], base_depth=4, max_depth=3)
    assert lattice.leaves_meeting(Box.of((0, 0, 0), (0.5, 0.5, 0.5))) == [
        lattice.locate((0.2,) * 3)
    ]


def test_non_dyadic_bounds_share_exact_coordinates():
    world = BoxWorld(Box.of((0.1, -0.3), (1.7, 2.9)), [Box.of((0.4, 0.2), (0.9, 1.1))])
    lattice = Lattice(world, radii=[0.0, 0.05], base_depth=2, max_depth=7)
    assert lattice.leaf_count > 100
    _assert_partition(lattice)
    _assert_adjacency(lattice)


@given(st.lists(st.integers(0, 10**6), min_size=1, max_size=25), st.sampled_from([2, 3]))
def test_property_adjacency_after_any_split_sequence(choices, dims):
    world = BoxWorld(Box.of((0,) * dims, (3.0,) * dims), [])
    lattice = Lattice(world, radii=[], base_depth=0, max_depth=4)
    for x in choices:
        leaves = [c for c in lattice.leaves() if lattice.depth(c) < 4]
        lattice.subdivide(leaves[x % len(leaves)])
    _assert_adjacency(lattice)
    _assert_partition(lattice)


class _CountingList(list):
    """A list that counts item reads (the octree walk's node visits)."""

    reads = 0

    def __getitem__(self, i):
        self.reads += 1
        return super().__getitem__(i)


def test_large_lattice_is_cheap():
    """~37k leaves in 3D: build, locate and neighbour queries stay cheap, in work units."""
    world = BoxWorld(Box.of((0, 0, 0), (64, 64, 32)), [Box.of((0, 0, 0), (64, 64, 3.3))])
    lattice = Lattice(world, radii=[0.0], base_depth=3, max_depth=7)
    assert lattice.leaf_count > 20_000
    # only cells that need it are subdivided: one occupancy query per child of a split cell
    assert lattice.occupancy_queries <= lattice.nodes_processed
    children = _CountingList(lattice._children)
    lattice._children = children
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 1, (2000, 3)) * np.array([64, 64, 32])
    found = [lattice.locate(p) for p in pts]
    for p, c in zip(pts[:50], found[:50]):
        assert lattice.box(c).contains_point(p)
    # a locate walks one root-to-leaf path (measured: 4.2 nodes on average, depth <= 7)
    assert children.reads <= (lattice.max_depth + 1) * len(pts), children.reads / len(pts)
    # adjacency spot check against brute force on a sample of leaves
    leaves = lattice.leaves()
    boxes = {c: lattice.box(c) for c in leaves}
    for c in rng.choice(leaves, 20):
        c = int(c)
        ref = {n for n in leaves if n != c and boxes[c].shared_face(boxes[n]) is not None}
        assert lattice.neighbors(c) == frozenset(ref)
