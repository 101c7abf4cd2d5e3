"""Open meshes (``closed = false``): thin opaque surfaces, no inside.

Truth is computed here, independently of the World: a segment is surely blocked when it crosses
a triangle's interior (Moller-Trumbore with a barycentric margin) and surely free when it misses
every triangle by that margin; labels are checked against dense samples of both kinds.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner.visibility import Label, Status, label_pair, verify_label
from planner.visibility.surface_check import shield, tri_misses_box
from planner.visibility.witness import verify_blocked_segment, verify_free_segment
from planner.world import Occupancy
from tests.planner.visibility.worlds import B, box_mesh, world

SAMPLES = 1500
MARGIN = 1e-7


def tri_truth(p: np.ndarray, q: np.ndarray, tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(surely blocked, surely free) per segment p[i] -> q[i] against (m, 3, 3) triangles."""
    d = q - p  # (n, 3)
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]  # (m, 3)
    h = np.cross(d[:, None, :], e2[None])  # (n, m, 3)
    det = np.einsum("mj,nmj->nm", e1, h)
    ok = np.abs(det) > 1e-12
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    s = p[:, None, :] - tris[None, :, 0]
    u = np.einsum("nmj,nmj->nm", s, h) * inv
    qv = np.cross(s, e1[None])
    v = np.einsum("nj,nmj->nm", d, qv) * inv
    t = np.einsum("mj,nmj->nm", e2, qv) * inv
    inside = ok & (u > MARGIN) & (v > MARGIN) & (u + v < 1 - MARGIN) & (t > MARGIN)
    inside &= t < 1 - MARGIN
    near = ~ok | ((u > -MARGIN) & (v > -MARGIN) & (u + v < 1 + MARGIN))
    near &= ~ok | ((t > -MARGIN) & (t < 1 + MARGIN))
    return inside.any(axis=1), ~near.any(axis=1)


def samples(a, b, rng, n=SAMPLES):
    p = a.lo_arr + rng.random((n, 3)) * a.size
    q = b.lo_arr + rng.random((n, 3)) * b.size
    return np.concatenate([p, np.repeat(a.corners(), 8, 0)]), np.concatenate(
        [q, np.tile(b.corners(), (8, 1))]
    )


def assert_sound(w, tris, a, b, lab: Label, rng) -> tuple[bool, bool]:
    """The label agrees with the sampled truth; returns (some sample blocked, some free)."""
    p, q = samples(a, b, rng)
    blocked, free = tri_truth(p, q, tris)
    if lab.status is Status.OCCLUDED:
        assert not free.any(), (lab, p[free][:1], q[free][:1])
    elif lab.status is Status.FULL:
        assert not blocked.any(), lab
    elif lab.status is Status.PARTIAL:
        assert verify_free_segment(w, a, b, seg=lab.free_segment)
        assert verify_blocked_segment(w, a, b, seg=lab.blocked_segment)
        fb, ff = tri_truth(*(np.asarray([x]) for x in lab.free_segment), tris)
        bb, _ = tri_truth(*(np.asarray([x]) for x in lab.blocked_segment), tris)
        assert ff[0] and bb[0]
    if lab.status is not Status.UNKNOWN and (
        lab.status is not Status.OCCLUDED or plan_like(w, a, b)
    ):
        assert verify_label(w, a, b, label=lab), lab  # check re-proves every label a plan can hold
    return bool(blocked.any()), bool(free.any())


def plan_like(w, a, b) -> bool:
    """A pair a plan's certificate can hold: one of the boxes is free (a robot's cell)."""
    return Occupancy.FREE in (w.box_occupancy(a), w.box_occupancy(b))


def open_world(*meshes):
    return world([("open", v, f) for v, f in meshes])


def tris_of(w) -> np.ndarray:
    return w.vertices[w.faces]


TRIANGLE = ([[20, 5, 0], [20, 35, 0], [20, 20, 20]], [[0, 1, 2]])


def grid_patch(x: float, lo, hi, n: int = 4):
    """A flat square in the plane x = const, (lo, hi) in (y, z), as an n x n grid of quads."""
    ys, zs = np.linspace(lo[0], hi[0], n + 1), np.linspace(lo[1], hi[1], n + 1)
    v = np.array([[x, y, z] for y in ys for z in zs])
    f = []
    for i in range(n):
        for j in range(n):
            a, b, c = i * (n + 1) + j, (i + 1) * (n + 1) + j, (i + 1) * (n + 1) + j + 1
            d = i * (n + 1) + j + 1
            f += [[a, b, c], [a, c, d]]
    return v, np.array(f)


def open_box(lo, hi, *, hole: float = 0.0):
    """The 6 faces of a box as open surfaces; the +x face with a square hole of side ``hole``
    at its centre (the face then split into 8 triangles around it)."""
    v, f = box_mesh(lo, hi)[1:]
    v, f = np.asarray(v, float), np.asarray(f)
    if hole <= 0:
        return v, f
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    tri = v[f]
    keep = ~np.all(np.isclose(tri[:, :, 0], hi[0]), axis=1)
    c = (lo + hi) / 2
    outer = [
        [hi[0], lo[1], lo[2]],
        [hi[0], hi[1], lo[2]],
        [hi[0], hi[1], hi[2]],
        [hi[0], lo[1], hi[2]],
    ]
    h = hole / 2
    inner = [[hi[0], c[1] - h, c[2] - h], [hi[0], c[1] + h, c[2] - h],
             [hi[0], c[1] + h, c[2] + h], [hi[0], c[1] - h, c[2] + h]]  # fmt: skip
    ring = np.array(outer + inner, float)
    base = len(v)
    faces = []
    for k in range(4):  # a frame of 8 triangles between the outer square and the hole
        o0, o1, i0, i1 = k, (k + 1) % 4, 4 + k, 4 + (k + 1) % 4
        faces += [[o0, o1, i1], [o0, i1, i0]]
    return np.concatenate([v, ring]), np.concatenate([f[keep], np.array(faces) + base])


# ---------------------------------------------------------------- world


def test_a_surface_is_its_triangles_only():
    w = open_world(TRIANGLE)
    assert w.solids[0].surface
    on = w.contains(np.array([[20.0, 20.0, 5.0], [19.0, 20.0, 5.0], [20.0, 4.0, 1.0]]))
    assert on.tolist() == [True, False, False]
    assert w.segment_blocked([10, 20, 5], [30, 20, 5])
    assert w.segment_blocked([20, 10, 1], [20, 30, 1])  # in the triangle's plane, across it
    assert not w.segment_blocked([10, 2, 5], [30, 2, 5])
    assert w.verify_blocked([10, 20, 5], [30, 20, 5])  # a transversal crossing
    assert not w.verify_blocked([20, 10, 1], [20, 30, 1])  # in the plane: no margin
    assert not w.verify_blocked([10, 5.0, 0.5], [30, 5.0, 0.5])  # misses the corner
    assert not w.verify_free([10, 20, 5], [30, 20, 5])


def test_a_closed_looking_surface_has_no_inside():
    lo, hi = [10, 10, 4], [20, 20, 14]
    v, f = box_mesh(lo, hi)[1:]
    surf, solid = world([("open", v, f)]), world([("mesh", v, f)])
    cell = B([14, 14, 8], [16, 16, 10])
    assert surf.box_occupancy(cell, radius=0.2) is Occupancy.FREE  # a robot may fly inside
    assert solid.box_occupancy(cell, radius=0.2) is Occupancy.BLOCKED
    assert not surf.contains(np.array([[15.0, 15, 9]]))[0]
    assert surf.box_occupancy(B([9.9, 14, 8], [10.1, 16, 10])) is Occupancy.MIXED
    assert surf.box_occupancy(B([10.5, 14, 8], [11, 16, 10]), radius=0.6) is Occupancy.MIXED
    rng = np.random.default_rng(3)
    inside2 = B([11, 11, 5], [13, 13, 7])
    for method in ("fast", "paper"):
        lab = label_pair(surf, cell, inside2, method=method)
        assert lab.status is Status.FULL, (method, lab)  # inside the "box": free space
        assert_sound(surf, tris_of(surf), cell, inside2, lab, rng)
        out = B([30, 14, 8], [32, 16, 10])
        lab = label_pair(surf, cell, out, method=method)
        assert_sound(surf, tris_of(surf), cell, out, lab, rng)
        if method == "fast":
            assert lab.status is Status.OCCLUDED, lab  # through a wall, from inside


# ---------------------------------------------------------------- hand cases


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_single_triangle_occluder(method):
    w = open_world(TRIANGLE)
    rng = np.random.default_rng(0)
    a, b = B([10, 19, 4], [11, 21, 6]), B([29, 19, 4], [30, 21, 6])
    lab = label_pair(w, a, b, method=method)
    blocked, free = assert_sound(w, tris_of(w), a, b, lab, rng)
    assert blocked and not free
    if method == "fast":
        assert (lab.status, lab.proof) == (Status.OCCLUDED, "flat-occluder")
    # the same triangle does not cover a wider shaft: some segments pass beside it
    a2, b2 = B([10, 0, 1], [11, 8, 3]), B([29, 0, 1], [30, 8, 3])
    lab = label_pair(w, a2, b2, method=method)
    blocked, free = assert_sound(w, tris_of(w), a2, b2, lab, rng)
    assert blocked and free and lab.status is not Status.OCCLUDED
    if method == "fast":
        assert lab.status is Status.PARTIAL


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_flat_patch_occludes(method):
    w = open_world(grid_patch(20.0, (5, 2), (35, 18)))
    rng = np.random.default_rng(1)
    a, b = B([8, 10, 6], [12, 24, 12]), B([28, 12, 4], [34, 26, 14])
    lab = label_pair(w, a, b, method=method)
    blocked, free = assert_sound(w, tris_of(w), a, b, lab, rng)
    assert blocked and not free
    if method == "fast":
        assert lab.status is Status.OCCLUDED


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_open_box_with_a_gap(method):
    lo, hi = np.array([10.0, 10, 4]), np.array([20.0, 20, 14])
    w = open_world(open_box(lo, hi, hole=2.0))
    tris = tris_of(w)
    rng = np.random.default_rng(2)
    inner = B([14, 14, 8], [16, 16, 10])
    assert w.box_occupancy(inner, radius=0.3) is Occupancy.FREE
    through = B([26, 14, 8], [27, 16, 10])  # sees into the box through the hole in +x
    lab = label_pair(w, inner, through, method=method)
    blocked, free = assert_sound(w, tris, inner, through, lab, rng)
    assert free and lab.status is not Status.OCCLUDED
    forged = Label(status=Status.OCCLUDED, proof="parity")
    assert not verify_label(w, inner, through, label=forged)
    behind = B([14, 26, 8], [16, 27, 10])  # beyond the solid +y face
    lab = label_pair(w, inner, behind, method=method)
    blocked, free = assert_sound(w, tris, inner, behind, lab, rng)
    assert blocked and not free
    if method == "fast":
        assert lab.status is Status.OCCLUDED


def test_check_rejects_false_claims_on_surfaces():
    w = open_world(TRIANGLE)
    a, b = B([10, 0, 1], [11, 8, 3]), B([29, 0, 1], [30, 8, 3])
    assert not verify_label(w, a, b, label=Label(status=Status.OCCLUDED, proof="flat-occluder"))
    assert not verify_label(w, a, b, label=Label(status=Status.FULL, proof="hull"))
    # the corner segments slip under the triangle's rim (z = 0) by 1 cm
    a, b = B([10, 19, -0.01], [11, 21, 6]), B([29, 19, -0.01], [30, 21, 6])
    lab = label_pair(w, a, b)
    assert lab.status is Status.PARTIAL, lab
    assert not verify_label(w, a, b, label=Label(status=Status.OCCLUDED, proof="flat-occluder"))


# ---------------------------------------------------------------- exact re-proof


def test_exact_triangle_box_separation_matches_sampling():
    rng = np.random.default_rng(4)
    lo, hi = np.zeros(3), np.ones(3)
    for _ in range(150):
        tri = rng.uniform(-1.5, 2.5, (3, 3))
        u = rng.random((4000, 2))
        u = np.where(u.sum(axis=1, keepdims=True) > 1, 1 - u, u)
        pts = tri[0] + u[:, :1] * (tri[1] - tri[0]) + u[:, 1:] * (tri[2] - tri[0])
        touched = np.all((pts >= lo) & (pts <= hi), axis=1).any()
        if touched:
            assert not tri_misses_box(tri, lo, hi)
    # exact touching counts as meeting: a triangle with a vertex on a box corner
    assert not tri_misses_box(np.array([[1.0, 1, 1], [2, 1, 1], [2, 2, 3]]), lo, hi)
    assert tri_misses_box(np.array([[1.0 + 1e-15 * 4, 1, 1], [2, 1, 1], [2, 2, 3]]), lo, hi)


def test_exact_shield_needs_the_rim_outside_the_shaft():
    w = open_world(TRIANGLE)
    f = np.arange(len(w.faces))
    a, b = B([10, 19, 4], [11, 21, 6]), B([29, 19, 4], [30, 21, 6])
    assert shield(w, f, (a.lo_arr, a.hi_arr, b.lo_arr, b.hi_arr))
    a, b = B([10, 19, 0], [11, 21, 6]), B([29, 19, 0], [30, 21, 6])  # the rim at z = 0 grazes
    assert not shield(w, f, (a.lo_arr, a.hi_arr, b.lo_arr, b.hi_arr))
    g = B([19, 19, 4], [21, 21, 6])  # a box through the triangle: S meets it
    assert not shield(w, f, (a.lo_arr, a.hi_arr, g.lo_arr, g.hi_arr))


# ---------------------------------------------------------------- random worlds


def random_open_world(rng):
    meshes = []
    lo = rng.uniform([6, 6, 2], [14, 14, 4])
    meshes.append(open_box(lo, lo + rng.uniform([8, 8, 6], [14, 14, 10]), hole=rng.uniform(1, 4)))
    for _ in range(int(rng.integers(2, 6))):  # loose triangles
        c = rng.uniform([4, 4, 2], [36, 36, 16])
        meshes.append((c + rng.normal(0, 5, (3, 3)), [[0, 1, 2]]))
    x = rng.uniform(24, 34)
    meshes.append(grid_patch(x, rng.uniform([0, 0], [10, 4]), rng.uniform([26, 12], [40, 20]), 3))
    return open_world(*meshes)


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_random_open_worlds_are_sound(method):
    rng = np.random.default_rng(7 if method == "fast" else 8)
    counts = {s: 0 for s in Status}
    for _ in range(3):
        w = random_open_world(rng)
        tris = tris_of(w)
        for _ in range(10 if method == "fast" else 6):
            boxes = []
            for _ in range(2):
                size = rng.uniform(0.3, 5, 3)
                lo = rng.uniform(0, 1, 3) * (np.array([40, 40, 20]) - size)
                boxes.append(B(lo, lo + size))
            lab = label_pair(w, boxes[0], boxes[1], method=method, seed=int(rng.integers(99)))
            counts[lab.status] += 1
            assert_sound(w, tris, boxes[0], boxes[1], lab, rng)
    assert counts[Status.OCCLUDED] + counts[Status.PARTIAL] + counts[Status.FULL] > 0, counts
