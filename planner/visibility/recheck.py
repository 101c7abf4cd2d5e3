"""Independent re-proofs of FULL and OCCLUDED for ``check`` (``verify_label``).

They share no assumption with the provers (``fast``, ``paper``): no FCL, no convex pieces of
meshes, no parity or curtain argument in floating point (open meshes are re-proved by an
exact parity argument of their own). What they trust is the World's definition of the
obstacles: the triangles, the exact pieces of the primitive obstacles and each obstacle's
membership predicate (``planner.visibility.certify``).

FULL: H = conv(A ∪ B) (boxes grown by ``World.delta``) meets no triangle by a complete
separating-axis test (hull facets, the triangle's normal, edge-edge cross products), and one
point of H lies in no obstacle. H being connected and disjoint from every boundary, it is then
free. When a triangle is too close to call, A or B is halved and every sub-hull must pass: the
sub-hulls cover H (every segment A→B is a segment of one sub-pair).

OCCLUDED: every segment from A to B meets an obstacle when, for each sub-pair of a bounded
midpoint subdivision (sub-pairs cover every segment), one of:

- inside: the sub-box A' or B' lies in an obstacle (certified);
- blocker: a convex set K meets all 64 corner segments (then every segment, Cohen-Or et al.),
  with K an exact piece of a primitive obstacle, or a mesh-shell polytope or terrain column
  certified to lie in an obstacle; or K a mesh-shell polytope that the shell's triangles
  separate from A or from B (``Solids.crossed``: different winding numbers);
- surface: the triangles of an open mesh near the pair shield B' from A', by an exact parity
  argument (:mod:`planner.visibility.surface_check`, rational arithmetic);
- cross-section: a plane strictly between A' and B' whose section X of the shaft (grown by EPS)
  is certified to lie in an obstacle: every segment crosses the plane inside X. Planes tried:
  through the middle of the longest obstacle run of the central segment, normal to it and
  along the mean normal of the run's entry and exit faces; then axis planes.

Nothing sampled is taken as a proof (the central segment's crossings only choose planes); a
budget bounds the work and an exhausted budget answers False.
"""

from __future__ import annotations

import weakref

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from planner.core.geometry import Box
from planner.visibility.certify import Solids
from planner.visibility.geom import (
    EPS,
    BoxPair,
    corners3,
    lift_box,
    segments_meet,
    tris_maybe_meet_hull,
)
from planner.visibility.occluders import terrain_columns
from planner.visibility.surface_check import shield

FULL_LEAVES = 64
OCCLUDED_LEAVES = 1024
SECTIONS = 6  # axis-plane sections tried per sub-pair and axis

_SOLIDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def solids(world) -> Solids:
    """The per-world raw geometry, built once per World and cached with it."""
    s = _SOLIDS.get(world)
    if s is None:
        s = _SOLIDS[world] = Solids(world)
    return s


def _halves(a: Box, b: Box) -> list[tuple[Box, Box]] | None:
    """The pair with its larger box cut in two at the midpoint of its longest side."""
    split_a = float(np.max(a.size)) >= float(np.max(b.size))
    box = a if split_a else b
    ax = int(np.argmax(box.size))
    if box.size[ax] <= 0:
        return None
    c = (box.lo[ax] + box.hi[ax]) / 2.0
    left = Box(box.lo, tuple(c if i == ax else v for i, v in enumerate(box.hi)))
    right = Box(tuple(c if i == ax else v for i, v in enumerate(box.lo)), box.hi)
    return [(left, b), (right, b)] if split_a else [(a, left), (a, right)]


def _subdivide(a: Box, b: Box, leaf, *, budget: int, refuted=None) -> bool:
    """True if ``leaf`` holds for every sub-pair of a midpoint subdivision of (a, b) within
    ``budget`` leaf evaluations; False at once when ``refuted`` holds for a sub-pair whose leaf
    failed (a proof that the claim is false).
    """
    stack = [(a, b)]
    spent = 0
    while stack:
        pa, pb = stack.pop()
        spent += 1
        if spent > budget:
            return False
        if leaf(pa, pb):
            continue
        if refuted is not None and refuted(pa, pb):
            return False
        kids = _halves(pa, pb)
        if kids is None:
            return False
        stack.extend(kids)
    return True


# ---------------------------------------------------------------- FULL


def _hull(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Facet planes and edge directions of conv(pts) (full-dimensional). The hull is joggled
    (always simplicial); each plane's offset is then re-fit to the exact points (plus round-off),
    so every plane is a true halfspace containing conv(pts).
    """
    h = ConvexHull(pts, qhull_options="QJ")
    planes = _supporting(h.equations[:, :3], pts)
    e = np.concatenate([h.simplices[:, [0, 1]], h.simplices[:, [1, 2]], h.simplices[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    return planes, np.concatenate([np.eye(3), pts[e[:, 1]] - pts[e[:, 0]]])


def full_again(world, a: Box, b: Box, *, budget: int = FULL_LEAVES) -> bool:
    """Independent proof that conv(a ∪ b) misses every obstacle (module docstring)."""
    data = solids(world)

    def free(pa: Box, pb: Box) -> bool:
        pts = world.hull_points(pa, pb)
        f = data.faces_near(None, pts.min(axis=0), pts.max(axis=0))
        if len(f) == 0:
            return True
        planes, dirs = _hull(pts)
        return not tris_maybe_meet_hull(data.tris[f], planes, pts, edge_dirs=dirs).any()

    def blocked_centre(pa: Box, pb: Box) -> bool:  # a blocked segment: not FULL
        return bool(world.segment_blocked(pa.center, pb.center))

    if not _subdivide(a, b, free, budget=budget, refuted=blocked_centre):
        return False
    return not world.contains(world.hull_points(a, b)[:1])[0]


# ---------------------------------------------------------------- OCCLUDED


def occluded_again(world, a: Box, b: Box, *, budget: int = OCCLUDED_LEAVES) -> bool:
    """Independent proof that every segment from a to b meets an obstacle (module docstring)."""
    data = solids(world)

    def leaf(pa: Box, pb: Box) -> bool:
        alo, ahi = lift_box(pa)
        blo, bhi = lift_box(pb)
        if data.box_in_solid(alo, ahi) or data.box_in_solid(blo, bhi):
            return True
        sh = BoxPair(alo=alo, ahi=ahi, blo=blo, bhi=bhi)
        return _blocker(data, sh) or _cross_section(data, sh) or _surface(data, sh)

    def free_centre(pa: Box, pb: Box) -> bool:  # a verified free segment: not OCCLUDED
        return bool(world.verify_free(pa.center, pb.center))

    return _subdivide(a, b, leaf, budget=budget, refuted=free_centre)


def _blocks(planes: np.ndarray, sh: BoxPair) -> np.ndarray:
    """(c,) bool: each padded convex set shrunk by EPS meets all 64 corner segments."""
    if len(planes) == 0:
        return np.zeros(0, dtype=bool)
    return np.asarray(segments_meet(sh.p, sh.q, planes, shrink=EPS).all(axis=-1), dtype=bool)


def _blocker(data: Solids, sh: BoxPair) -> bool:
    ex = data.exact
    if len(ex):
        near = np.flatnonzero(np.all((ex.lo <= sh.hi) & (ex.hi >= sh.lo), axis=1))
        if _blocks(ex.planes[near], sh).any():
            return True
    for k, (planes, lo, hi, _, _) in enumerate(data.shells):
        if np.all((lo <= sh.hi) & (hi >= sh.lo)):
            pl = planes.copy()
            pl[:, 3] -= EPS  # the certified set
            if _blocks(pl[None], sh)[0] and (
                data.shell_in_solid(k) or data.crossed(k, [(sh.alo, sh.ahi), (sh.blo, sh.bhi)])
            ):
                return True
    cols = terrain_columns(data, sh)  # type: ignore[arg-type]  # duck-typed: heightfields, lo, hi
    for pl in cols:
        shrunk = pl.copy()
        shrunk[:, 3] -= EPS
        if _blocks(shrunk[None], sh)[0] and data.column_in_solid(pl):
            return True
    return False


def _surface(data: Solids, sh: BoxPair) -> bool:
    """The triangles of the open meshes near the pair (all, else those of one mesh) shield B
    from A (exact parity, :func:`planner.visibility.surface_check.shield`).
    """
    near = [data.faces_near(i, sh.lo, sh.hi) for i in data.surfaces]
    near = [f for f in near if len(f)]
    if len(near) > 1:  # all open meshes together first: they may block only jointly
        near.insert(0, np.concatenate(near))
    return any(shield(data.world, f, (sh.alo, sh.ahi, sh.blo, sh.bhi)) for f in near)


def _cross_section(data: Solids, sh: BoxPair) -> bool:
    """Some plane strictly between A and B cuts the shaft in a section X that lies in an
    obstacle: first the plane through the deepest obstacle point of the central segment,
    normal to it (it converges under subdivision wherever that segment crosses a solid's
    interior), then axis planes between the near triangles' vertices.
    """
    ca = corners3(sh.alo - EPS, sh.ahi + EPS)
    cb = corners3(sh.blo - EPS, sh.bhi + EPS)
    p, q = np.repeat(ca, 8, axis=0), np.tile(cb, (8, 1))
    for n, c in _planes(data, sh):
        sa, sb = ca @ n, cb @ n
        if not (sa.max() < c - EPS and sb.min() > c + EPS):
            continue
        t = (c - p @ n) / ((q - p) @ n)
        x = p + t[:, None] * (q - p)
        held = data.solids_at(x.mean(axis=0))
        if not held:
            continue  # the section's centroid is in no obstacle
        hull_pts, planes, dirs = _section(x, n, c)
        if data.flat_in_solid(hull_pts, planes, dirs, held=held):
            return True
    return False


def _planes(data: Solids, sh: BoxPair):
    """Candidate (unit normal n, offset c) planes, oriented so that A lies below (n·x < c):
    through the middle of the longest run of the central segment inside an obstacle, normal to
    the segment and along the mean of the run's entry and exit faces (a wall's mid-plane when
    they are parallel); then axis planes between the near triangles' vertices.
    """
    ma, mb = (sh.alo + sh.ahi) / 2.0, (sh.blo + sh.bhi) / 2.0
    axis = mb - ma
    length = float(np.linalg.norm(axis))
    if length > 0:
        u = axis / length
        for n, x0 in _deep_points(data, ma, mb):
            yield u, float(u @ x0)
            if n is not None:
                yield n, float(n @ x0)
    f = data.faces_near(None, sh.lo, sh.hi)
    gap_lo = np.minimum(sh.ahi, sh.bhi) + 2 * EPS
    gap_hi = np.maximum(sh.alo, sh.blo) - 2 * EPS
    for k in np.argsort(-(gap_hi - gap_lo)):
        if gap_hi[k] <= gap_lo[k]:
            break
        sign = 1.0 if sh.ahi[k] < sh.blo[k] else -1.0
        for c in _positions(data.tris[f][..., k].ravel(), gap_lo[k], gap_hi[k]):
            yield sign * np.eye(3)[k], sign * c


def _deep_points(data: Solids, p: np.ndarray, q: np.ndarray):
    """(n or None, x0): the middle x0 of the longest interval of p→q between consecutive
    triangle crossings that lies in an obstacle, with the mean unit normal n of the two faces
    bounding it (oriented along q - p). Only chooses planes: nothing here is a proof.
    """
    d = q - p
    f = data.faces_near(None, np.minimum(p, q), np.maximum(p, q))
    t, normals = _crossings(data.tris[f], p, d)
    ends = np.r_[0.0, t, 1.0]
    mids = (ends[:-1] + ends[1:]) / 2.0
    inside = data.world.contains(p + mids[:, None] * d)
    if not inside.any():
        return
    j = int(np.argmax(np.where(inside, ends[1:] - ends[:-1], -1.0)))
    n = None
    if 0 < j < len(t):
        m = normals[j - 1] + normals[j]
        if np.linalg.norm(m) > 1e-9:
            n = m / np.linalg.norm(m)
    yield n, p + mids[j] * d


def _crossings(tris: np.ndarray, p: np.ndarray, d: np.ndarray):
    """Sorted parameters t in (0, 1) where p + t d crosses the triangles, and the unit normals
    of the crossed triangles oriented along d (Moller-Trumbore; approximate).
    """
    e1, e2 = tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    h = np.cross(d, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-12 * (1.0 + np.abs(det).max(initial=0.0))
    det = np.where(ok, det, 1.0)
    s = p - tris[:, 0]
    u = np.einsum("ij,ij->i", s, h) / det
    qv = np.cross(s, e1)
    v = (qv @ d) / det
    t = np.einsum("ij,ij->i", e2, qv) / det
    hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0) & (t < 1)
    n = np.cross(e1[hit], e2[hit])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    n *= np.sign(n @ d)[:, None]
    order = np.argsort(t[hit])
    return t[hit][order], n[order]


def _positions(coords: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Plane positions in (lo, hi): midpoints between consecutive vertex coordinates, widest
    gaps first (a section there crosses no triangle of the near obstacles' faces).
    """
    v = np.unique(np.concatenate([[lo, hi], coords[(coords > lo) & (coords < hi)]]))
    mids = (v[:-1] + v[1:]) / 2.0
    return mids[np.argsort(-(v[1:] - v[:-1]), kind="stable")][:SECTIONS]


def _section(x: np.ndarray, n: np.ndarray, c: float):
    """The certified section: conv(x) thickened by round-off along n (it contains the exact
    section), as (points, halfspaces containing it, directions including its edges).
    """
    pad = 1e-9 * (1.0 + abs(c) + float(np.abs(x).max()))
    pts = np.concatenate([x + pad * n, x - pad * n])
    u = np.cross(n, np.eye(3)[int(np.argmin(np.abs(n)))])
    u /= np.linalg.norm(u)
    v = np.cross(n, u)
    normals = [n[None], -n[None], u[None], -u[None], v[None], -v[None]]
    dirs = [np.eye(3), n[None], u[None], v[None]]
    try:
        h = ConvexHull(np.c_[x @ u, x @ v], qhull_options="QJ")
        normals.append(h.equations[:, :1] * u + h.equations[:, 1:2] * v)
        ring = x[h.vertices]
        dirs.append(np.roll(ring, -1, axis=0) - ring)
    except QhullError:  # a flat or point pair: its box in the plane bounds it
        pass
    return pts, _supporting(np.concatenate(normals), pts), np.concatenate(dirs)


def _supporting(normals: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(k, 4) halfspaces n·x <= d containing the points: d = max n·p plus round-off."""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    d = (pts @ n.T).max(axis=0)
    return np.c_[n, d + 1e-12 * (1.0 + np.abs(d))]
