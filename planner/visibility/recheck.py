"""Independent re-proofs of FULL and OCCLUDED for ``check`` (``verify_label``).

They share no assumption with the provers (``fast``, ``paper``): no FCL, no convex pieces of
meshes, no parity or curtain argument. What they trust is the World's definition of the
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
  certified to lie in an obstacle;
- cross-section: a plane x_k = c strictly between A' and B' whose section X of the shaft (grown
  by EPS) is certified to lie in an obstacle: every segment crosses the plane inside X.

Nothing is sampled; a budget bounds the work and an exhausted budget answers False.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, QhullError

from planner.geometry import Box
from planner.visibility.certify import Solids
from planner.visibility.geom import EPS, corners3, lift_box, segments_meet, tris_maybe_meet_hull
from planner.visibility.occluders import terrain_columns

FULL_LEAVES = 64
OCCLUDED_LEAVES = 256
SECTIONS = 12  # cross-section planes tried per sub-pair and axis

_SOLIDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def solids(world) -> Solids:
    """The per-world raw geometry, built once per World and cached with it."""
    s = _SOLIDS.get(world)
    if s is None:
        s = _SOLIDS[world] = Solids(world)
    return s


@dataclass(slots=True)
class _Pair:
    """Two 3D boxes and their 64 corner segments (``occluders.Shaft`` without the hull)."""

    alo: np.ndarray
    ahi: np.ndarray
    blo: np.ndarray
    bhi: np.ndarray
    p: np.ndarray = field(init=False)
    q: np.ndarray = field(init=False)
    lo: np.ndarray = field(init=False)
    hi: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.p = np.repeat(corners3(self.alo, self.ahi), 8, axis=0)
        self.q = np.tile(corners3(self.blo, self.bhi), (8, 1))
        self.lo = np.minimum(self.alo, self.blo)
        self.hi = np.maximum(self.ahi, self.bhi)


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


def _subdivide(a: Box, b: Box, leaf, budget: int) -> bool:
    """True if ``leaf`` holds for every sub-pair of a midpoint subdivision of (a, b) within
    ``budget`` leaf evaluations."""
    stack = [(a, b)]
    spent = 0
    while stack:
        pa, pb = stack.pop()
        spent += 1
        if spent > budget:
            return False
        if leaf(pa, pb):
            continue
        kids = _halves(pa, pb)
        if kids is None:
            return False
        stack.extend(kids)
    return True


# ---------------------------------------------------------------- FULL


def _hull(pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Facet planes and edge directions of conv(pts) (full-dimensional). The hull is joggled
    (always simplicial); each plane's offset is then re-fit to the exact points (plus round-off),
    so every plane is a true halfspace containing conv(pts)."""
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
        return not tris_maybe_meet_hull(data.tris[f], planes, pts, dirs).any()

    if not _subdivide(a, b, free, budget):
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
        sh = _Pair(alo, ahi, blo, bhi)
        return _blocker(data, sh) or _cross_section(data, sh)

    return _subdivide(a, b, leaf, budget)


def _blocks(planes: np.ndarray, sh: _Pair) -> np.ndarray:
    """(c,) bool: each padded convex set shrunk by EPS meets all 64 corner segments."""
    if len(planes) == 0:
        return np.zeros(0, dtype=bool)
    return segments_meet(sh.p, sh.q, planes, shrink=EPS).all(axis=-1)


def _blocker(data: Solids, sh: _Pair) -> bool:
    ex = data.exact
    if len(ex):
        near = np.flatnonzero(np.all((ex.lo <= sh.hi) & (ex.hi >= sh.lo), axis=1))
        if _blocks(ex.planes[near], sh).any():
            return True
    for k, (planes, lo, hi, _) in enumerate(data.shells):
        if np.all((lo <= sh.hi) & (hi >= sh.lo)):
            pl = planes.copy()
            pl[:, 3] -= EPS  # the certified set
            if _blocks(pl[None], sh)[0] and data.shell_in_solid(k):
                return True
    cols = terrain_columns(data, sh)
    for pl in cols:
        shrunk = pl.copy()
        shrunk[:, 3] -= EPS
        if _blocks(shrunk[None], sh)[0] and data.column_in_solid(pl):
            return True
    return False


def _cross_section(data: Solids, sh: _Pair) -> bool:
    ca = corners3(sh.alo - EPS, sh.ahi + EPS)
    cb = corners3(sh.blo - EPS, sh.bhi + EPS)
    p, q = np.repeat(ca, 8, axis=0), np.tile(cb, (8, 1))
    gap_lo = np.minimum(sh.ahi, sh.bhi) + 2 * EPS
    gap_hi = np.maximum(sh.alo, sh.blo) - 2 * EPS
    order = np.argsort(-(gap_hi - gap_lo))
    f = data.faces_near(None, sh.lo, sh.hi)
    for k in order:
        if gap_hi[k] <= gap_lo[k]:
            break
        for c in _positions(data.tris[f][..., k].ravel(), gap_lo[k], gap_hi[k]):
            t = (c - p[:, k]) / (q[:, k] - p[:, k])
            x = p + t[:, None] * (q - p)
            x[:, k] = c
            planes, dirs = _section_planes(x, k, c)
            if data.flat_in_solid(x, planes, dirs):
                return True
    return False


def _positions(coords: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Plane positions in (lo, hi): midpoints between consecutive vertex coordinates, widest
    gaps first (a section there crosses no triangle of the near obstacles' faces)."""
    v = np.unique(np.concatenate([[lo, hi], coords[(coords > lo) & (coords < hi)]]))
    mids = (v[:-1] + v[1:]) / 2.0
    return mids[np.argsort(-(v[1:] - v[:-1]), kind="stable")][:SECTIONS]


def _section_planes(x: np.ndarray, k: int, c: float) -> tuple[np.ndarray, np.ndarray]:
    """Halfspaces containing the flat section conv(x) in the plane x_k = c (the plane from both
    sides, and its in-plane edges), and directions including its edges."""
    e = np.eye(3)[k]
    planes = [np.r_[e, c], np.r_[-e, -c]]
    dirs = [np.eye(3)]
    other = [i for i in range(3) if i != k]
    normals = np.concatenate([np.eye(3)[other], -np.eye(3)[other]])  # the section's box
    try:
        h = ConvexHull(x[:, other], qhull_options="QJ")
        n = np.zeros((len(h.equations), 3))
        n[:, other] = h.equations[:, :2]
        normals = np.concatenate([normals, n])
        ring = x[h.vertices]
        dirs.append(np.roll(ring, -1, axis=0) - ring)
    except QhullError:  # a flat or point pair: its box in the plane bounds it
        pass
    return np.concatenate([np.array(planes), _supporting(normals, x)]), np.concatenate(dirs)


def _supporting(normals: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(k, 4) halfspaces n·x <= d containing the points: d = max n·p plus round-off."""
    n = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    d = (pts @ n.T).max(axis=0)
    return np.c_[n, d + 1e-12 * (1.0 + np.abs(d))]
