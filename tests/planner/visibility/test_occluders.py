"""The geometric building blocks against brute-force truth: the 64-corner convex-occluder test,
triangle/box and triangle/hull overlap, robust crossings, the curtain and parity proofs, BSP
splits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial import ConvexHull

from planner.visibility import context, occluders
from planner.visibility.geom import (
    EPS,
    Shaft,
    corners3,
    hull_planes,
    pad_planes,
    segment_crossings,
    segments_meet,
    tris_maybe_meet_box,
    tris_maybe_meet_hull,
)
from planner.visibility.polytope import Poly, separated, split
from tests.planner.visibility.worlds import B, l_prism_mesh, world


def _random_convex(rng):
    pts = rng.normal(size=(12, 3)) * rng.uniform(0.5, 3, 3) + rng.uniform(-2, 2, 3)
    h = ConvexHull(pts)
    return np.c_[h.equations[:, :3], -h.equations[:, 3]]


def test_corner_test_matches_dense_sampling():
    """If all 64 corner segments meet the (shrunk) convex set, so do sampled segments; when the
    test fails, a sampled or corner segment misses it (the vertex theorem is an equivalence)."""
    rng = np.random.default_rng(1)
    proved = refuted = 0
    for _ in range(300):
        planes = _random_convex(rng)
        alo = rng.uniform(-8, -4, 3) * [1, 0.3, 0.3]
        blo = rng.uniform(4, 8, 3) * [1, 0.3, 0.3]
        sh = Shaft(alo, alo + rng.uniform(0.1, 3, 3), blo, blo + rng.uniform(0.1, 3, 3))
        got = occluders._blocks_all(pad_planes([planes]), sh, shrink=EPS)[0]
        p = sh.alo + rng.random((4000, 3)) * (sh.ahi - sh.alo)
        q = sh.blo + rng.random((4000, 3)) * (sh.bhi - sh.blo)
        meet = segments_meet(p, q, planes, shrink=0.0)
        if got:
            proved += 1
            assert meet.all()
        else:
            refuted += 1
            corner = segments_meet(sh.p, sh.q, planes, shrink=EPS)
            assert not corner.all()
    assert proved > 20 and refuted > 20


def test_triangle_box_overlap_never_misses_a_contact():
    rng = np.random.default_rng(2)
    tris = rng.uniform(-3, 3, (3000, 3, 3))
    lo, hi = np.array([-1.0, -0.5, -0.8]), np.array([1.0, 0.7, 0.4])
    maybe = tris_maybe_meet_box(tris, lo, hi)
    # truth by sampling points of each triangle
    w = rng.dirichlet([1, 1, 1], 400)
    pts = np.einsum("sk,nkj->nsj", w, tris)
    inside = np.all((pts >= lo) & (pts <= hi), axis=2).any(axis=1)
    assert np.all(maybe[inside])
    assert (~maybe).sum() > 500  # and it does exclude far triangles


def test_triangle_hull_overlap_never_misses_a_contact():
    rng = np.random.default_rng(3)
    pts = np.concatenate(
        [corners3(np.zeros(3), np.ones(3)), corners3(np.array([5, 2, 0.0]), np.array([6, 4, 2.0]))]
    )
    planes = hull_planes(pts)
    dirs = np.concatenate([np.eye(3), (pts[8:][None] - pts[:8][:, None]).reshape(-1, 3)])
    tris = rng.uniform(-2, 8, (3000, 3, 3)) * [1, 0.8, 0.5]
    maybe = tris_maybe_meet_hull(tris, planes, pts, edge_dirs=dirs)
    w = rng.dirichlet([1, 1, 1], 400)
    tp = np.einsum("sk,nkj->nsj", w, tris)
    inside = np.all(np.einsum("nsj,kj->nsk", tp, planes[:, :3]) <= planes[:, 3], axis=2).any(axis=1)
    assert np.all(maybe[inside])
    assert (~maybe).sum() > 300


def test_crossings_are_exact_or_refused():
    tri = np.array([[[0, 0, 0], [1, 0, 0], [0, 1, 0]]], float)
    assert segment_crossings(np.array([0.2, 0.2, -1]), np.array([0.2, 0.2, 1]), tri).tolist() == [
        True
    ]
    assert segment_crossings(np.array([2, 2, -1]), np.array([2, 2, 1]), tri).tolist() == [False]
    # through an edge or a vertex: too close to call
    assert segment_crossings(np.array([0.5, 0, -1]), np.array([0.5, 0, 1]), tri) is None
    assert segment_crossings(np.array([0, 0, -1]), np.array([0, 0, 1]), tri) is None
    # in the triangle's plane
    assert segment_crossings(np.array([-1, 0.2, 0]), np.array([2, 0.2, 0]), tri) is None


def test_bsp_split_keeps_the_volume():
    rng = np.random.default_rng(4)
    for _ in range(50):
        cell = Poly.box(np.zeros(3), np.ones(3))
        pieces = [cell]
        for _ in range(4):
            n = rng.normal(size=3)
            n /= np.linalg.norm(n)
            d = float(n @ rng.uniform(0, 1, 3))
            nxt = []
            for c in pieces:
                lo, hi = split(c, np.r_[n, d], 1e-9)
                nxt += [x for x in (lo, hi) if x is not None]
            pieces = nxt
        vol = sum(ConvexHull(c.vertices).volume for c in pieces)
        assert vol == pytest.approx(1.0, rel=1e-9)
        # every cell is exactly its halfspaces: its vertices satisfy them
        for c in pieces:
            assert np.all(c.vertices @ c.planes[:, :3].T - c.planes[:, 3] <= 1e-9)
    a, b = Poly.box(np.zeros(3), np.ones(3)), Poly.box(np.array([1.0, 1, 1]), np.array([2.0, 2, 2]))
    assert not separated(
        a.vertices, a.planes, vj=b.vertices, pj=b.planes, tol=1e-9
    )  # vertex contact
    c = Poly.box(np.array([1.1, 0, 0]), np.array([2.0, 1, 1]))
    assert separated(a.vertices, a.planes, vj=c.vertices, pj=c.planes, tol=1e-9)


def _shaft(a, b):
    from planner.visibility.geom import lift_box

    return Shaft(*lift_box(a), *lift_box(b))


def test_curtain_proves_a_diagonal_ridge_that_no_column_blocks():
    n = 41
    x, y = np.meshgrid(np.linspace(0, 40, n), np.linspace(0, 40, n))
    h = np.where(np.abs(x - y) < 2.5, 10.0, 0.5)  # a diagonal ridge 10 m high
    w = world([("heights", [0, 0], [40, 40], h)])
    ctx = context(w)
    sh = _shaft(B([28, 4, 1], [32, 8, 4]), B([4, 28, 1], [8, 32, 4]))
    assert occluders.curtain(ctx, sh)[0]
    assert not occluders.convex_occluder(ctx, sh)[0]
    over = _shaft(B([28, 4, 12], [32, 8, 14]), B([4, 28, 12], [8, 32, 14]))
    assert not occluders.curtain(ctx, over)[0]
    along = _shaft(B([4, 6, 1], [8, 8, 4]), B([30, 32, 1], [34, 34, 4]))  # beside the ridge
    assert not occluders.curtain(ctx, along)[0]


def test_parity_proves_a_non_convex_mesh_and_refuses_a_gap():
    w = world([l_prism_mesh([16, 4, 0], 12, 20)])
    ctx = context(w)
    assert not ctx.pieces  # not convex: no piece to lean on
    rng = np.random.default_rng(0)
    sh = _shaft(B([2, 10, 2], [6, 14, 6]), B([34, 10, 2], [38, 14, 6]))
    assert occluders.parity(ctx, sh, rng)[0]
    beside = _shaft(B([2, 20, 2], [6, 24, 6]), B([34, 20, 2], [38, 24, 6]))  # past the arm
    assert not occluders.parity(ctx, beside, rng)[0]
    # A straddles the arm's back face x = 19: segments from x > 19 are free
    touching = _shaft(B([18, 10, 2], [20, 14, 6]), B([34, 10, 2], [38, 14, 6]))
    assert not occluders.parity(ctx, touching, rng)[0]
    # A straddles the front face x = 16: the back face alone still blocks every segment
    front = _shaft(B([14, 10, 2], [17, 14, 6]), B([34, 10, 2], [38, 14, 6]))
    assert occluders.parity(ctx, front, rng)[0]


def test_convex_meshes_become_pieces():
    from tests.planner.visibility.worlds import box_mesh, icosphere_mesh

    w = world(
        [
            icosphere_mesh([10, 10, 10], 3, 1),
            box_mesh([20, 20, 2], [24, 26, 8]),
            l_prism_mesh([30, 2, 0], 6, 4),
        ]
    )
    ctx = context(w)
    assert sorted(p.solid for p in ctx.pieces) == [0, 1]
    for p in ctx.pieces:
        assert np.all(p.vertices @ p.planes[:, :3].T - p.planes[:, 3] <= 1e-9)
