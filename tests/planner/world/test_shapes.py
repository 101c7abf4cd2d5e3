"""Obstacle solids against hand-computed geometry: closedness, volumes, planes, conventions."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from planner.core.geometry import Box
from planner.world.segments import points_in_cells
from planner.world.shapes import build_solids, turbine_parts
from planner.world.terrain import build_heightfields
from tests.planner.world.scenes import box, make_scene, sphere, terrain, turbine


def _tm(vertices, faces) -> trimesh.Trimesh:
    return trimesh.Trimesh(vertices, faces, process=False)


def _check_piece_planes(piece):
    n = piece.planes[:, :3]
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    # every vertex satisfies every plane, every plane is tight at some vertex
    val = piece.vertices @ n.T - piece.planes[:, 3]
    assert val.max() < 1e-9
    assert np.all(np.abs(val).min(axis=0) < 1e-9)


def test_box_solid_is_closed_with_one_exact_piece():
    (s,) = build_solids(make_scene([box((1, 2, 3), (4, 6, 8))]))
    assert s.kind == "box" and len(s.faces) == 12 and s.exact_pieces and len(s.pieces) == 1
    tm = _tm(s.vertices, s.faces)
    assert tm.is_watertight and tm.is_winding_consistent
    assert tm.volume == pytest.approx(3 * 4 * 5)  # positive: outward
    np.testing.assert_allclose(s.lo, (1, 2, 3))
    np.testing.assert_allclose(s.hi, (4, 6, 8))
    p = s.pieces[0]
    _check_piece_planes(p)
    assert points_in_cells(np.array([[2.5, 4, 5.5], [4, 6, 8], [4.01, 4, 5]]), p.planes[None])[
        :, 0
    ].tolist() == [True, True, False]


def test_2d_boxes_are_lifted_and_other_types_rejected():
    (s,) = build_solids(make_scene([box((1, 2), (4, 6))], dims=2))
    np.testing.assert_allclose(s.lo, (1, 2, -1))
    np.testing.assert_allclose(s.hi, (4, 6, 2))
    with pytest.raises(ValueError, match="2D"):
        build_solids(make_scene([terrain([[0, 1], [1, 0]], (0, 0), (4, 4))], dims=2))


def test_heightmap_volume_and_height_convention():
    # heights[j][i] at x = i*dx, y = j*dy; one square split along (0,0)-(1,1)
    sc = make_scene([terrain([[0.0, 0.0], [0.0, 4.0]], (0, 0), (2, 2))])
    (s,) = build_solids(sc)
    hf = build_heightfields(sc)[0]
    assert hf.zbot == -1.0  # world min z 0, min height 0, one metre below
    # along the (0,0)-(1,1) diagonal the surface is linear: centre height = (0 + 4) / 2
    assert hf.height_at(1.0, 1.0) == pytest.approx(2.0)
    # lower triangle (0,0),(2,0),(2,2): plane z = y; upper (0,0),(2,2),(0,2): z = x
    np.testing.assert_allclose(hf.height_at([1.5, 0.5, 2.0], [0.5, 1.5, 2.0]), [1.0, 1.0, 4.0])
    assert hf.height_at_point(1.5, 0.5) == pytest.approx(1.0)
    assert hf.height_at(2.1, 1.0) == -np.inf
    tm = _tm(s.vertices, s.faces)
    assert tm.is_watertight and tm.is_winding_consistent
    # volume over zbot: each triangle has area 2 and mean height 4/3
    assert tm.volume == pytest.approx(2 * 2 * (4 / 3 + 1))
    assert len(s.pieces) == 2 and s.exact_pieces
    for p in s.pieces:
        _check_piece_planes(p)
    assert sum(_tm(*_prism_mesh(p)).volume for p in s.pieces) == pytest.approx(tm.volume)
    assert hf.cell_min.tolist() == [[0.0]] and hf.cell_max.tolist() == [[4.0]]


def _prism_mesh(p):
    hull = trimesh.convex.convex_hull(p.vertices)
    return hull.vertices, hull.faces


def test_heightmap_pieces_union_equals_surface_solid():
    rng = np.random.default_rng(3)
    h = rng.uniform(0, 6, (5, 7))  # 5 rows along y, 7 columns along x
    sc = make_scene([terrain(h, (4, 8), (40, 30))])
    (s,) = build_solids(sc)
    hf = build_heightfields(sc)[0]
    assert hf.nx == 7 and hf.ny == 5 and hf.dx == pytest.approx(6) and hf.dy == pytest.approx(5.5)
    assert len(s.pieces) == 2 * 6 * 4
    np.testing.assert_allclose(hf.heights[2, 3], h[2, 3])
    assert hf.height_at(4 + 3 * 6, 8 + 2 * 5.5) == pytest.approx(h[2, 3])
    pts = rng.uniform((0, 5, -2), (44, 33, 7), (20000, 3))
    in_pieces = np.zeros(len(pts), dtype=bool)
    for p in s.pieces:
        in_pieces |= points_in_cells(pts, p.planes[None])[:, 0]
    in_hf = hf.contains(pts)
    np.testing.assert_array_equal(in_pieces, in_hf)
    tm = _tm(s.vertices, s.faces)
    assert tm.is_watertight
    inside_mesh = tm.contains(pts)
    far = np.abs(pts[:, 2] - hf.height_at(pts[:, 0], pts[:, 1])) > 1e-6
    np.testing.assert_array_equal(inside_mesh[far], in_hf[far])
    # min_under is a lower bound of the surface over a 2D box
    lo, hi = np.array([10.0, 12.0]), np.array([17.0, 20.0])
    xs, ys = np.meshgrid(np.linspace(10, 17, 50), np.linspace(12, 20, 50))
    assert hf.min_under(lo, hi) <= hf.height_at(xs, ys).min() + 1e-12
    assert hf.min_under(np.array([0.0, 0.0]), np.array([5.0, 5.0])) == -np.inf


def test_turbine_parts_closed_convex_and_placed():
    t = turbine(
        10,
        20,
        1.0,
        hub_height=30.0,
        rotor_radius=12.0,
        yaw_deg=30.0,
        rotor_deg=0.0,
        tower_radius=1.5,
        blade_width=1.0,
        blade_thickness=0.4,
    )
    (s,) = build_solids(make_scene([t]))
    assert s.kind == "turbine" and len(s.pieces) == 6 and s.exact_pieces
    tm = _tm(s.vertices, s.faces)
    comps = tm.split(only_watertight=False)
    assert len(comps) == 6 and all(c.is_watertight and c.volume > 0 for c in comps)
    for p in s.pieces:
        _check_piece_planes(p)
    tower, nacelle, hub, *blades = s.pieces
    u = np.array([np.cos(np.radians(30)), np.sin(np.radians(30)), 0.0])
    base = np.array([10.0, 20.0, 1.0])
    centre = base + [0, 0, 30.0] + 3.5 * 1.5 * u
    # tower: 16-gon from radius 1.5 at the base to 0.9 at the hub height
    assert len(tower.vertices) == 32 and tower.vertices[:, 2].min() == pytest.approx(1.0)
    r = np.linalg.norm(tower.vertices[:, :2] - base[:2], axis=1)
    np.testing.assert_allclose(np.sort(r), [0.9] * 16 + [1.5] * 16)
    for b in blades:
        along = (b.vertices - centre) @ u
        np.testing.assert_allclose(np.abs(along), 0.2)  # rotor plane perpendicular to yaw
        radial = np.linalg.norm((b.vertices - centre) - np.outer(along, u), axis=1)
        assert radial.max() == pytest.approx(np.hypot(12.0, 0.5))
        # blades lie in front of the tower: every blade point is farther along u than the tower
        assert along.min() + 3.5 * 1.5 > ((tower.vertices - base) @ u).max()
    assert blades[0].vertices[:, 2].max() == pytest.approx(31.0 + 12.0)  # blade 0 points up
    assert s.hi[2] == pytest.approx(43.0)
    assert len(turbine_parts(t)) == 6


def test_mesh_solid_merges_duplicates():
    ico = sphere((5, 5, 5), 2.0, subdivisions=1)
    tri = ico.vertices[ico.faces].reshape(-1, 3)  # triangle soup: duplicated vertices
    soup = type(ico)(index=0, file="x", vertices=tri, faces=np.arange(len(tri)).reshape(-1, 3))
    (s,) = build_solids(make_scene([soup]))
    assert len(s.vertices) == len(ico.vertices) and s.pieces == () and not s.exact_pieces
    assert _tm(s.vertices, s.faces).is_watertight
    inward = type(ico)(index=0, file="x", vertices=ico.vertices, faces=ico.faces[:, ::-1])
    (s2,) = build_solids(make_scene([inward]))
    assert _tm(s2.vertices, s2.faces).volume == pytest.approx(_tm(ico.vertices, ico.faces).volume)
    assert _tm(s2.vertices, s2.faces).volume > 0


def test_solid_indices_follow_obstacle_order():
    sc = make_scene([box((0, 0, 0), (1, 1, 1)), terrain([[0, 1], [1, 0]]), turbine(30, 30)])
    solids = build_solids(sc)
    assert [s.index for s in solids] == [0, 1, 2]
    assert {p.solid for s in solids for p in s.pieces} == {0, 1, 2}
    assert all(Box.of(s.lo, s.hi).dims == 3 for s in solids)


def test_cells_overlapping_matches_brute_force():
    sc = make_scene([terrain(np.zeros((5, 7)), (4, 8), (40, 30))])  # dx = 6, dy = 5.5
    hf = build_heightfields(sc)[0]
    rng = np.random.default_rng(4)
    pts = np.concatenate(
        [
            rng.uniform((0, 4), (44, 34), (300, 2)),
            4 + 6 * rng.integers(-1, 8, (100, 2)) * [1, 0] + [0, 8],
        ]
    )
    for k in range(200):
        a, b = pts[k], pts[k] + rng.uniform(0, 8, 2) * (k % 4 != 0)
        want = {
            (j, i)
            for j in range(4)
            for i in range(6)
            if 4 + 6 * i <= b[0]
            and 4 + 6 * (i + 1) >= a[0]
            and 8 + 5.5 * j <= b[1]
            and 8 + 5.5 * (j + 1) >= a[1]
        }
        sl = hf.cells_overlapping(a, b)
        got = (
            set()
            if sl is None
            else {
                (j, i)
                for j in range(sl[0].start, sl[0].stop)
                for i in range(sl[1].start, sl[1].stop)
            }
        )
        assert got == want, (a, b)
