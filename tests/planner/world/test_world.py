"""World geometry against hand-computed truth (walls, slits, containment, grazing, 2D); the
seeded random worlds are in ``test_random_worlds.py``."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import trimesh

from planner.core.geometry import Box
from planner.world import Occupancy, World
from tests.planner.world.scenes import (
    box,
    make_scene,
    mesh,
    random_world,
    sphere,
    terrain,
    turbine,
)

P, B = Box.point, Box.of


@pytest.fixture(scope="module")
def wall_world() -> World:
    # wall x in [30, 34], full width in y, 20 m high
    return World(make_scene([box((30, 0, 0), (34, 64, 20))]))


def test_wall_between_two_boxes(wall_world: World):
    w = wall_world
    a, b = B((5, 30, 5), (8, 34, 8)), B((50, 30, 5), (55, 34, 8))
    assert not w.hull_free(a, b)
    assert w.segment_blocked((6, 32, 6), (52, 32, 6))
    assert w.solid_at_segment((6, 32, 6), (52, 32, 6)) == 0
    assert w.verify_blocked((6, 32, 6), (52, 32, 6), margin=0.1)
    assert not w.verify_free((6, 32, 6), (52, 32, 6))
    # over the wall
    a2, b2 = B((5, 30, 25), (8, 34, 28)), B((50, 30, 25), (55, 34, 28))
    assert w.hull_free(a2, b2)
    assert not w.segment_blocked((6, 32, 26), (52, 32, 26))
    assert w.solid_at_segment((6, 32, 26), (52, 32, 26)) is None
    assert w.verify_free((6, 32, 26), (52, 32, 26), margin=1.0)
    assert not w.verify_free((6, 32, 26), (52, 32, 26), margin=6.5)  # 6 m above the wall
    assert not w.verify_blocked((6, 32, 26), (52, 32, 26))
    # hull from low to high crosses the wall top
    assert not w.hull_free(a, b2)
    got = w.segments_blocked(
        np.array([[6, 32, 6], [6, 32, 26]]), np.array([[52, 32, 6], [52, 32, 26]])
    )
    assert got.tolist() == [True, False]


def test_wall_box_occupancy(wall_world: World):
    w = wall_world
    assert w.box_occupancy(B((31, 10, 5), (33, 12, 8))) is Occupancy.BLOCKED
    assert w.box_occupancy(B((20, 10, 5), (33, 12, 8))) is Occupancy.MIXED
    assert w.box_occupancy(B((20, 10, 5), (29, 12, 8))) is Occupancy.FREE
    # touching counts as not free (closed obstacles); a radius reaches the wall
    assert w.box_occupancy(B((20, 10, 5), (30, 12, 8))) is Occupancy.MIXED
    assert w.box_occupancy(B((20, 10, 5), (29, 12, 8)), radius=0.99) is Occupancy.FREE
    assert w.box_occupancy(B((20, 10, 5), (29, 12, 8)), radius=1.0) is Occupancy.MIXED
    assert w.box_occupancy(B((30, 0, 0), (34, 64, 20))) is Occupancy.BLOCKED
    assert w.box_occupancy(B((31, 10, 5), (33, 12, 8)), radius=5.0) is Occupancy.BLOCKED


@pytest.fixture(scope="module")
def slit_world() -> World:
    # a wall x in [30, 34] with a 0.2 m slit at y in [31.9, 32.1]
    return World(make_scene([box((30, 0, 0), (34, 31.9, 20)), box((30, 32.1, 0), (34, 64, 20))]))


def test_slit(slit_world: World):
    w = slit_world
    p, q = (2, 32, 10), (60, 32, 10)
    assert not w.segment_blocked(p, q)
    assert w.verify_free(p, q, margin=0.09)
    assert not w.verify_free(p, q, margin=0.11)
    assert w.hull_free(P(p), P(q))
    assert w.segment_blocked((2, 31.85, 10), (60, 31.85, 10))
    assert w.segment_blocked((2, 31.9, 10), (60, 31.9, 10))  # along the slit's face: touches
    assert not w.segment_blocked((2, 31.91, 10), (60, 31.91, 10))
    # a thin cone through the slit: half-width 0.05 at x = 60 is < 0.1 * 58 / 32 at the wall
    thin = B((60, 31.95, 9.9), (61, 32.05, 10.1))
    assert w.hull_free(P(p), thin)
    # a wider cone: at x = 30 its half-width is 0.3 * 28 / 58 = 0.145 > 0.1
    wide = B((60, 31.7, 9.9), (61, 32.3, 10.1))
    assert not w.hull_free(P(p), wide)
    # boxes wider than the slit on both sides
    assert not w.hull_free(B((5, 31.5, 9), (6, 32.5, 11)), B((50, 31.5, 9), (51, 32.5, 11)))
    assert w.box_occupancy(B((30, 31.95, 5), (34, 32.05, 6))) is Occupancy.FREE
    assert w.box_occupancy(B((30, 31.95, 5), (34, 32.05, 6)), radius=0.05) is Occupancy.MIXED


def test_slit_sweep_cone_clearance():
    """A cone from a point through a slit of width s in a full-height wall: with B's half-width
    h, the cone's widest point inside the wall is h * 32 / 58 (at x = 34, towards B's face at
    x = 60). Overlap (h > s/2 * 58/32) must never read free; clear by 20 delta must read free."""
    rng = np.random.default_rng(17)
    for _ in range(12):
        s = float(rng.uniform(0.01, 0.5))
        w = World(
            make_scene(
                [box((30, 0, 0), (34, 32 - s / 2, 64)), box((30, 32 + s / 2, 0), (34, 64, 64))]
            )
        )
        h_crit = s / 2 * 58 / 32
        for rel in np.concatenate([10 ** rng.uniform(-6, -1, 6), -(10 ** rng.uniform(-6, -1, 6))]):
            h = h_crit * (1 + rel)
            got = w.hull_free(P((2, 32, 10)), B((60, 32 - h, 9.9), (61, 32 + h, 10.1)))
            clearance = (h_crit - h) * 32 / 58
            if clearance <= 0:
                assert not got, (s, rel)
            elif clearance > 20 * w.delta:
                assert got, (s, rel)


def test_hull_inside_closed_mesh():
    w = World(make_scene([sphere((32, 32, 32), 10.0, subdivisions=3)]))
    a, b = B((28, 30, 30), (30, 32, 32)), B((34, 33, 33), (36, 35, 35))
    assert not w.hull_free(a, b)
    assert w.box_occupancy(a) is Occupancy.BLOCKED
    assert w.box_occupancy(B((20, 20, 20), (44, 44, 44))) is Occupancy.MIXED
    assert w.box_occupancy(B((0, 0, 0), (10, 10, 10))) is Occupancy.FREE
    assert w.segment_blocked((29, 31, 31), (35, 34, 34))  # wholly inside: crosses no triangle
    assert w.segments_blocked(np.array([[29, 31, 31]]), np.array([[35, 34, 34]])).tolist() == [True]
    assert w.verify_blocked((29, 31, 31), (35, 34, 34), margin=0.5)
    assert not w.verify_free((29, 31, 31), (35, 34, 34))
    # through the sphere from outside: a crossing of its surface
    assert w.segment_blocked((5, 32, 32), (60, 32, 32))
    assert w.verify_blocked((5, 32, 32), (60, 32, 32), margin=0.5)
    assert w.hull_free(B((0, 0, 50), (5, 5, 55)), B((50, 0, 50), (60, 5, 55)))
    assert w.contains(np.array([[32, 32, 32], [32, 32, 45]])).tolist() == [True, False]


def test_box_and_segment_under_the_terrain():
    h = np.full((9, 9), 10.0)
    h[4, 4] = 14.0  # a peak in the middle
    w = World(make_scene([terrain(h)]))
    a, b = B((10, 10, 2), (12, 12, 4)), B((50, 50, 2), (52, 52, 4))
    assert w.box_occupancy(a) is Occupancy.BLOCKED
    assert not w.hull_free(a, b)
    assert w.segment_blocked((11, 11, 3), (51, 51, 3))
    assert w.segments_blocked(np.array([[11, 11, 3]]), np.array([[51, 51, 3]])).tolist() == [True]
    assert w.verify_blocked((11, 11, 3), (51, 51, 3), margin=0.5)
    # the peak (height 14 at (32, 32)) blocks a segment at z = 12 over the flat part
    assert w.segment_blocked((10, 32, 12), (54, 32, 12))
    assert not w.segment_blocked((10, 10, 12), (54, 10, 12))
    assert w.hull_free(B((10, 10, 11), (12, 12, 12)), B((50, 10, 11), (52, 12, 12)))
    assert w.box_occupancy(B((10, 10, 9), (12, 12, 11))) is Occupancy.MIXED
    assert w.box_occupancy(B((10, 10, 10.5), (12, 12, 11))) is Occupancy.FREE
    assert w.box_occupancy(B((10, 10, 10), (12, 12, 11))) is Occupancy.MIXED  # touches
    assert w.contains(np.array([[32, 32, 13.9], [32, 32, 14.1], [40, 40, 10.0]])).tolist() == [
        True,
        False,
        True,
    ]


def test_point_box_cone_grazing_an_edge():
    # obstacle [26, 30] x [0, 20] with the vertical edge x = 30, y = 20; p = (0, 30, z): the
    # segment to (60, 10, z) has y > 20 for x < 30 and passes through the edge itself at x = 30.
    # It only touches the obstacle, and obstacles are closed: blocked.
    w = World(make_scene([box((26, 0, 0), (30, 20, 40))]))
    p = (0.0, 30.0, 10.0)
    assert w.segment_blocked(p, (60, 10, 10))
    assert w.solid_at_segment(p, (60, 10, 10)) == 0
    assert not w.verify_free(p, (60, 10, 10))
    assert not w.verify_blocked(p, (60, 10, 10))  # grazing: no interior point
    assert not w.segment_blocked(p, (60, 10.02, 10))  # passes 0.01 above the edge at x = 30
    assert w.verify_free(p, (60, 10.02, 10), margin=1e-3)
    assert not w.verify_free(p, (60, 10.02, 10), margin=1e-2)
    # the cone from p to B touches the edge exactly along its extreme segment p -> (60, 10)
    assert not w.hull_free(P(p), B((60, 10, 8), (62, 14, 12)))
    assert w.hull_free(P(p), B((60, 10.02, 8), (62, 14, 12)))
    # a segment lying in the face plane y = 20 touches the face
    assert w.segment_blocked((0, 20, 10), (31, 20, 10))
    assert not w.segment_blocked((0, 20, 10), (25.9, 20, 10))
    assert not w.segment_blocked((0, 20.001, 10), (31, 20.001, 10))


def test_2d_lifted_world():
    w = World(make_scene([box((30, 0), (34, 40)), box((10, 50), (20, 60))], dims=2))
    assert w.dimensions == 2 and w.bounds == B((0, 0, 0), (64, 64, 1))
    assert w.segment_blocked((5, 20), (50, 20))
    assert not w.segment_blocked((5, 45), (50, 45))
    assert w.segment_blocked((5, 40), (50, 40))  # along the top edge of the wall
    assert not w.hull_free(B((5, 10), (8, 12)), B((50, 10), (55, 12)))
    assert w.hull_free(B((5, 42), (8, 45)), B((50, 42), (55, 48)))
    assert not w.hull_free(P((5, 45)), B((25, 55), (26, 65)))  # the cone clips the box (10..20)
    assert w.box_occupancy(B((31, 5), (33, 6))) is Occupancy.BLOCKED
    assert w.box_occupancy(B((25, 5), (33, 6))) is Occupancy.MIXED
    assert w.box_occupancy(B((25, 5), (29, 6))) is Occupancy.FREE
    assert w.box_occupancy(B((25, 5), (29, 6)), radius=1.5) is Occupancy.MIXED
    assert w.contains(np.array([[32, 5], [40, 5]])).tolist() == [True, False]
    got = w.segments_blocked(np.array([[5, 20], [5, 45]]), np.array([[50, 20], [50, 45]]))
    assert got.tolist() == [True, False]
    assert w.verify_free((5, 45), (50, 45), margin=1.0)
    assert w.verify_blocked((5, 20), (50, 20), margin=1.0)
    with pytest.raises(ValueError):
        w.contains(np.zeros((2, 4)))


def test_turbine_blades_block_and_gaps_are_free():
    t = turbine(
        32,
        32,
        0,
        hub_height=30,
        rotor_radius=12,
        yaw_deg=0,
        rotor_deg=0,
        tower_radius=1.0,
        blade_width=1.0,
        blade_thickness=0.4,
    )
    w = World(make_scene([t]))
    c = np.array([32 + 3.5, 32, 30])  # rotor centre; the rotor plane is x = 35.5
    # along the rotor axis through blade 0 (pointing up, at z in [30.375, 42])
    assert w.segment_blocked(c + (-20, 0, 6), c + (20, 0, 6))
    assert w.verify_blocked(c + (-20, 0, 6), c + (20, 0, 6), margin=0.1)
    # between blade 0 (up) and blade 1 (at 120 degrees): free at 60 degrees
    d = np.array([0.0, np.sin(np.radians(60)), np.cos(np.radians(60))])
    q = c + 8 * d
    assert not w.segment_blocked(q + (-20, 0, 0), q + (20, 0, 0))
    assert w.verify_free(q + (-20, 0, 0), q + (20, 0, 0), margin=0.5)
    # the tower blocks at z = 10
    assert w.segment_blocked((0, 32, 10), (64, 32, 10))
    assert not w.segment_blocked((0, 33.1, 10), (64, 33.1, 10))


def test_contains_matches_analytic_truth_on_a_nonconvex_mesh():
    # a closed ring (annulus 2 < r < 6, |z| < 4, 64 sections) centred at (20, 20, 20)
    tm = trimesh.creation.annulus(r_min=2.0, r_max=6.0, height=8.0, sections=64)
    tm.apply_translation((20, 20, 20))
    assert tm.is_watertight
    w = World(make_scene([mesh(tm)]))
    rng = np.random.default_rng(7)
    pts = rng.uniform((12, 12, 14), (28, 28, 26), (6000, 3))
    r = np.hypot(pts[:, 0] - 20, pts[:, 1] - 20)
    z = np.abs(pts[:, 2] - 20)
    c = np.cos(np.pi / 64)  # the polygon lies between c * radius and radius
    truth = (r > 2.0) & (r < 6.0 * c) & (z < 4.0)
    clear = (
        (np.abs(r - 2.0) > 0.01)
        & ((r < 6.0 * c - 0.01) | (r > 6.0 + 0.01))
        & (np.abs(z - 4.0) > 0.01)
        & ((r < 2.0 * c - 0.01) | (r > 2.0))
    )
    got = w.contains(pts)
    np.testing.assert_array_equal(got[clear], truth[clear])
    assert truth[clear].mean() > 0.2 and clear.mean() > 0.9  # non-vacuous
    # the hole: a segment along the axis through the hole is free, one through the wall is not
    assert not w.segment_blocked((20, 20, 10), (20, 20, 30))
    assert w.segment_blocked((24, 20, 10), (24, 20, 30))
    # a cone through the hole (half-width 0.7 * sqrt(2) < 2 at the ring's top) is free; a
    # wider one (half-width 2.8 at z = 24) is not
    assert w.hull_free(P((20, 20, 10)), B((19, 19, 30), (21, 21, 31)))
    assert not w.hull_free(P((20, 20, 10)), B((16, 16, 30), (24, 24, 31)))


def test_empty_world_and_degenerate_inputs():
    w = World(make_scene([]))
    assert w.hull_free(P((1, 1, 1)), P((5, 5, 5)))
    assert not w.segment_blocked((0, 0, 0), (1, 1, 1))
    assert w.box_occupancy(B((0, 0, 0), (1, 1, 1))) is Occupancy.FREE
    assert w.segments_blocked(np.zeros((0, 3)), np.zeros((0, 3))).shape == (0,)
    w = World(make_scene([box((30, 0, 0), (34, 64, 20)), sphere((10, 10, 10), 3)]))
    pts = np.array([[32, 5, 5], [10, 10, 10], [0, 0, 0], [30, 5, 5]], dtype=float)
    expect = [True, True, False, True]  # zero-length segments: inside, inside, outside, on a face
    assert w.segments_blocked(pts, pts).tolist() == expect
    assert w.segments_blocked_exact(pts, pts).tolist() == expect
    assert [w.segment_blocked(p, p) for p in pts] == expect
    assert w.box_occupancy(P((32, 5, 5))) is Occupancy.BLOCKED
    assert w.box_occupancy(P((29, 5, 5))) is Occupancy.FREE
    assert not w.hull_free(P((32, 5, 5)), P((32, 5, 5)))
    assert w.hull_free(P((28, 5, 5)), P((28, 5, 5)))
    with pytest.raises(ValueError):
        w.box_occupancy(P((0, 0, 0)), radius=-1.0)
    with pytest.raises(ValueError):
        w.verify_free((0, 0, 0), (1, 1, 1), margin=-1e-3)
    with pytest.raises(ValueError):
        w.segment_blocked((0, 0), (1, 1))  # 2D points in a 3D world


def test_world_pickles_as_its_scene():
    w = World(random_world(0))
    w2 = pickle.loads(pickle.dumps(w))
    rng = np.random.default_rng(0)
    p, q = rng.uniform(0, 64, (500, 3)), rng.uniform(0, 64, (500, 3))
    np.testing.assert_array_equal(w.segments_blocked(p, q), w2.segments_blocked(p, q))
    assert len(w2.pieces) == len(w.pieces) and w2.faces.shape == w.faces.shape
