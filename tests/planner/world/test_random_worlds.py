"""Seeded random worlds against dense sampling and independent references (hull test,
exact and embree segment tests, verification, occupancy, a 2D analytic reference)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.world import Occupancy, World
from tests.planner.world.scenes import box, make_scene, random_world, sample_in

P, B = Box.point, Box.of

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module", params=SEEDS)
def rworld(request) -> World:
    return World(random_world(request.param))


def _random_pair(rng: np.random.Generator) -> tuple[Box, Box]:
    c = rng.uniform((2, 2, 2), (62, 62, 50))
    d = c + rng.normal(0, 12, 3)
    sa = rng.uniform(0, 5, 3) * (rng.uniform() < 0.8)  # 20 % points
    sb = rng.uniform(0, 5, 3) * (rng.uniform() < 0.9)
    return B(c, c + sa), B(d, d + sb)


def _segments_between(a: Box, b: Box, n: int, rng: np.random.Generator):
    """n segments a -> b: all corner pairs first, then uniform endpoints."""
    ca, cb = a.corners(), b.corners()
    i, j = np.meshgrid(np.arange(len(ca)), np.arange(len(cb)), indexing="ij")
    p, q = ca[i.ravel()], cb[j.ravel()]
    m = n - len(p)
    p = np.concatenate([p, sample_in(a, m, rng)[-m:] if a.size.any() else np.tile(ca[0], (m, 1))])
    q = np.concatenate([q, sample_in(b, m, rng)[-m:] if b.size.any() else np.tile(cb[0], (m, 1))])
    return p, q


def test_hull_free_never_free_where_a_sampled_segment_is_blocked(rworld: World):
    rng = np.random.default_rng(11)
    free = blocked_seen = 0
    for _ in range(40):
        a, b = _random_pair(rng)
        if rworld.hull_free(a, b):
            free += 1
            p, q = _segments_between(a, b, 2000, rng)
            assert not rworld.segments_blocked_exact(p, q).any(), (a, b)
        else:
            blocked_seen += 1
    assert free >= 8 and blocked_seen >= 8  # both outcomes exercised


def test_hull_free_sound_on_near_grazing_hulls(rworld: World):
    """Thin cones and slabs passing within 1e-4 .. 0.3 m of obstacle vertices and edges."""
    rng = np.random.default_rng(12)
    verts = np.concatenate([p.vertices for p in rworld.pieces] + [rworld.vertices])
    free = 0
    for _ in range(300):
        v = verts[rng.integers(len(verts))]
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        o = rng.normal(size=3)
        o *= 10 ** rng.uniform(-4, -0.5) / np.linalg.norm(o)
        length = rng.uniform(2, 15)
        a0, b0 = v - length * u + o, v + length * u + o
        a = B(a0, a0 + rng.uniform(0, 0.3, 3) * (rng.uniform() < 0.5))
        b = B(b0, b0 + rng.uniform(0, 0.3, 3))
        if rworld.hull_free(a, b):
            free += 1
            p, q = _segments_between(a, b, 2000, rng)
            assert not rworld.segments_blocked_exact(p, q).any(), (a, b)
    assert free >= 5


def _test_segments(w: World, rng: np.random.Generator, n: int):
    """Uniform segments, segments ending near obstacle vertices, segments inside solids."""
    p = rng.uniform(0, 64, (n, 3))
    q = p + rng.normal(0, 15, (n, 3))
    k = n // 3
    verts = w.vertices[rng.integers(0, len(w.vertices), k)]
    q[:k] = verts + rng.normal(0, 0.05, (k, 3))
    inside = rng.uniform(0, 64, (20 * n, 3))
    inside = inside[w.contains(inside)][: n // 10]
    p[k : k + len(inside)] = inside
    q[k : k + len(inside)] = inside + rng.normal(0, 0.3, inside.shape)
    return p, q


def test_segment_blocked_agrees_with_dense_point_sampling(rworld: World):
    rng = np.random.default_rng(5)
    p, q = _test_segments(rworld, rng, 300)
    exact = np.array([rworld.segment_blocked(a, b) for a, b in zip(p, q)])
    t = np.linspace(0, 1, 1500)
    pts = p[:, None] + t[None, :, None] * (q - p)[:, None]
    sampled = rworld.contains(pts.reshape(-1, 3)).reshape(len(p), -1).any(axis=1)
    # a sampled point inside an obstacle proves the segment blocked
    assert not (sampled & ~exact).any()
    # blocked with no sample inside: the segment only grazes (meets an obstacle over less than
    # the sample spacing); a finer sampling of those finds the contact region or nothing
    graze = np.flatnonzero(exact & ~sampled)
    assert len(graze) <= 0.02 * len(p)
    for i in graze:
        assert not rworld.verify_blocked(p[i], q[i], margin=1e-2 * np.linalg.norm(q[i] - p[i]))
    assert 0.2 < exact.mean() < 0.9


def test_segments_blocked_agrees_with_the_exact_test(rworld: World):
    rng = np.random.default_rng(6)
    p, q = _test_segments(rworld, rng, 6000)
    fast = rworld.segments_blocked(p, q)
    exact = rworld.segments_blocked_exact(p, q)
    differ = np.flatnonzero(fast != exact)
    assert len(differ) <= 0.002 * len(p)  # measured: 0 on these seeds
    for i in differ:  # only near-grazing segments may differ
        assert not rworld.verify_free(p[i], q[i], margin=1e-4)
        assert not rworld.verify_blocked(p[i], q[i], margin=1e-4)
    # the two exact paths agree: one segment at a time (terrain by grid traversal) and
    # all-at-once clipping against every piece (terrain prisms included)
    some = rng.choice(len(p), 300, replace=False)
    single = np.array([rworld.segment_blocked(p[i], q[i]) for i in some])
    np.testing.assert_array_equal(single, rworld.segments_blocked_exact(p[some], q[some]))
    np.testing.assert_array_equal(single, exact[some])


def test_segments_through_vertices_disagree_only_when_grazing(rworld: World):
    """Segments through piece vertices exactly (half of them axis-aligned: along edges and in
    face planes). Measured: about 7 % differ between float32 and float64, all near-grazing."""
    rng = np.random.default_rng(13)
    verts = np.concatenate([p.vertices for p in rworld.pieces])
    n = 3000
    v = verts[rng.integers(len(verts), size=n)]
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u[: n // 2] = 0.0
    u[np.arange(n // 2), rng.integers(0, 3, n // 2)] = rng.choice([-1.0, 1.0], n // 2)
    p, q = v - 5 * u, v + rng.uniform(2, 10, (n, 1)) * u
    fast = rworld.segments_blocked(p, q)
    exact = rworld.segments_blocked_exact(p, q)
    differ = np.flatnonzero(fast != exact)
    assert len(differ) <= 0.15 * n
    for i in differ:
        assert not rworld.verify_free(p[i], q[i], margin=1e-4)
        assert not rworld.verify_blocked(p[i], q[i], margin=1e-4)


def test_verify_never_contradicts_segment_blocked(rworld: World):
    rng = np.random.default_rng(8)
    p, q = _test_segments(rworld, rng, 1500)
    exact = rworld.segments_blocked_exact(p, q)
    vf = np.array([rworld.verify_free(a, b, margin=1e-6) for a, b in zip(p, q)])
    vb = np.array([rworld.verify_blocked(a, b, margin=1e-6) for a, b in zip(p, q)])
    assert not (vf & exact).any()
    assert not (vb & ~exact).any()
    assert not (vf & vb).any()
    assert (vf | vb).mean() > 0.97  # almost every segment gets a proof one way


def test_box_occupancy_agrees_with_dense_sampling(rworld: World):
    rng = np.random.default_rng(9)
    seen = {o: 0 for o in Occupancy}
    g = np.linspace(0, 1, 9)
    grid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    deep = rng.uniform(0, 64, (20000, 3))
    deep = deep[rworld.contains(deep)]
    for k in range(150):
        lo = rng.uniform(0, 60, 3) if k % 3 else deep[k]
        size = rng.uniform(0.2, 6, 3) if k % 3 else rng.uniform(0.05, 1.0, 3)
        r = float(rng.choice([0.0, 0.0, 0.3, 1.0]))
        bx = B(lo, lo + size)
        occ = rworld.box_occupancy(bx, radius=r)
        seen[occ] += 1
        if occ is Occupancy.FREE:
            g2 = bx.grown(r)
            assert not rworld.contains(g2.lo_arr + grid * g2.size).any()
            # and no segment between two grid points meets an obstacle
            pts = g2.lo_arr + grid * g2.size
            i = rng.integers(0, len(pts), (200, 2))
            assert not rworld.segments_blocked_exact(pts[i[:, 0]], pts[i[:, 1]]).any()
        elif occ is Occupancy.BLOCKED:
            assert rworld.contains(bx.lo_arr + grid * bx.size).all()
    assert all(v >= 3 for v in seen.values()), seen


def _segment_meets_rect(p, q, lo, hi) -> bool:
    """Independent closed 2D segment-rectangle test (Liang-Barsky)."""
    t0, t1 = 0.0, 1.0
    for k in range(2):
        d = q[k] - p[k]
        if d == 0:
            if p[k] < lo[k] or p[k] > hi[k]:
                return False
            continue
        a, b = (lo[k] - p[k]) / d, (hi[k] - p[k]) / d
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t0 <= t1


def test_2d_random_world_against_an_analytic_reference():
    rng = np.random.default_rng(21)
    rects = []
    for _ in range(10):
        lo = rng.uniform(0, 56, 2)
        size = rng.uniform(0.1, 8, 2) if rng.uniform() < 0.7 else rng.uniform((0.1, 5), (0.3, 20))
        rects.append((lo, lo + size))
    w = World(make_scene([box(a, b) for a, b in rects], dims=2))
    p = rng.uniform(0, 64, (3000, 2))
    q = p + rng.normal(0, 12, (3000, 2))
    truth = np.array(
        [any(_segment_meets_rect(a, b, lo, hi) for lo, hi in rects) for a, b in zip(p, q)]
    )
    np.testing.assert_array_equal(w.segments_blocked_exact(p, q), truth)
    fast = w.segments_blocked(p, q)
    assert (fast != truth).sum() <= 3
    # FULL test: never free where a sampled segment between the 2D boxes is blocked
    free = 0
    for _ in range(60):
        c = rng.uniform(0, 62, 2)
        d = c + rng.normal(0, 10, 2)
        a, b = B(c, c + rng.uniform(0, 3, 2)), B(d, d + rng.uniform(0, 3, 2))
        if w.hull_free(a, b):
            free += 1
            sp, sq = _segments_between(a, b, 500, rng)
            assert not any(
                _segment_meets_rect(x, y, lo, hi) for x, y in zip(sp, sq) for lo, hi in rects
            )
    assert free >= 10
