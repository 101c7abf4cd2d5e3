"""Lattice on the real World: occupancy against sampling, partition, adjacency, locate."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.lattice import Lattice
from planner.scene import load_scene
from planner.world import Occupancy, World
from tests.planner.lattice.fakes import brute_adjacency_np, code_scene


def _worlds():
    yield "wildlife", lambda repo: World(load_scene(repo / "scenes" / "wildlife_count.toml"))
    yield (
        "boxes-2d",
        lambda repo: World(
            code_scene(
                [Box.of((14, 0), (16, 20)), Box.of((20, 24), (20.2, 32)), Box.of((3, 3), (9, 9))],
                {"R": Box.of((26, 26), (30, 30))},
                bounds=Box.of((0, 0), (32, 32)),
            )
        ),
    )


@pytest.fixture(scope="module", params=[name for name, _ in _worlds()])
def built(request, repo):
    make = dict(_worlds())[request.param]
    world = make(repo)
    radii = [0.0, 0.2] if world.dimensions == 2 else [0.2]
    return (
        world,
        radii,
        Lattice(world, radii=radii, base_depth=2, max_depth=4 if world.dimensions == 3 else 7),
    )


def test_occupancy_matches_world_and_sampling(built):
    world, radii, lattice = built
    rng = np.random.default_rng(0)
    leaves = lattice.leaves()
    assert lattice.leaf_count == len(leaves) > 500
    kinds = {"free": 0, "blocked": 0}
    for c in leaves:
        box = lattice.box(c)
        occ = {r: world.box_occupancy(box, radius=r) for r in radii}
        if lattice.depth(c) < lattice.max_depth:
            assert len(set(occ.values())) == 1 and Occupancy.MIXED not in occ.values()
        for r in radii:
            assert lattice.is_free(c, r) == (occ[r] is Occupancy.FREE)
            assert lattice.occupancy(c, r) is occ[r]
        r = max(radii)
        if lattice.is_free(c, r) and kinds["free"] < 300:
            kinds["free"] += 1
            g = box.grown(r)
            pts = rng.uniform(g.lo_arr, g.hi_arr, (64, box.dims))
            assert not np.asarray(world.contains(np.concatenate([pts, g.corners()]))).any()
        if lattice.is_blocked(c) and kinds["blocked"] < 300:
            kinds["blocked"] += 1
            pts = rng.uniform(box.lo_arr, box.hi_arr, (64, box.dims))
            assert np.asarray(world.contains(pts)).all()
    assert kinds["free"] > 0
    if world.dimensions == 3:
        assert kinds["blocked"] > 0


def test_partition_adjacency_and_locate(built):
    world, _, lattice = built
    leaves = lattice.leaves()
    vol = sum(float(np.prod(lattice.box(c).size)) for c in leaves)
    assert vol == pytest.approx(float(np.prod(lattice.bounds.size)), rel=1e-12)
    ref = brute_adjacency_np(lattice, leaves)
    for c in leaves:
        assert lattice.neighbors(c) == frozenset(ref[c])
    lo = np.array([lattice.box(c).lo for c in leaves])
    hi = np.array([lattice.box(c).hi for c in leaves])
    rng = np.random.default_rng(1)
    pts = rng.uniform(lattice.bounds.lo_arr, lattice.bounds.hi_arr, (300, lattice.dimensions))
    pts = np.concatenate([pts, lo[rng.choice(len(leaves), 100)]])  # corners: ties
    for p in pts:
        inside = np.flatnonzero(np.all((lo <= p) & (p <= hi), axis=1))
        assert lattice.locate(p) == min(leaves[i] for i in inside)


def test_refining_the_real_lattice_keeps_adjacency(built):
    world, radii, base = built
    lattice = Lattice(world, radii=radii, base_depth=2, max_depth=base.max_depth)
    rng = np.random.default_rng(5)
    free = [c for c in lattice.free_leaves(max(radii)) if lattice.depth(c) < lattice.max_depth]
    for c in rng.choice(free, min(40, len(free)), replace=False):
        lattice.subdivide(int(c))
    leaves = lattice.leaves()
    ref = brute_adjacency_np(lattice, leaves)
    assert all(lattice.neighbors(c) == frozenset(ref[c]) for c in leaves)
    assert lattice.nodes_processed == base.nodes_processed + 40 * 2**lattice.dimensions
