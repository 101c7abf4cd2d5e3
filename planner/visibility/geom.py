"""Float64 primitives for the visibility tests: shafts, segment clipping, triangle overlap.

Every predicate here is *conservative in a stated direction*: the name says which answer is a
proof (``*_blocks`` / ``*_inside`` return True only when proven with a margin; ``maybe_*`` return
False only when the contact is excluded with a margin). Shapes: points (n, 3) float64, planes
(k, 4) rows (nx, ny, nz, d) meaning ``n·x <= d`` with unit n.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError
from threadpoolctl import ThreadpoolController

from planner.core.geometry import Box
from planner.world.segments import PAD_D, clip_interval

# Absolute geometric margin in metres: far above float64 round-off for coordinates up to ~1e4 m,
# far below any feature that matters.
EPS = 1e-6


@cache
def _blas() -> ThreadpoolController:
    return ThreadpoolController()  # finds this process's BLAS libraries once (a few ms)


def one_blas_thread() -> Any:
    """A context in which BLAS runs on one thread (about 20 µs to enter and leave).

    Labels are computed inside it: SLSQP's iterates (the paper method's NLP witnesses) round
    differently with another BLAS thread count, and Ray runs its tasks with
    ``OMP_NUM_THREADS=1``. One thread gives the same labels, bit for bit, in this process, in
    any pool worker and on any executor.
    """
    return _blas().limit(limits=1, user_api="blas")


def lift_box(box: Box) -> tuple[np.ndarray, np.ndarray]:
    """(3,), (3,) float64 corners of the box in 3D (2D boxes lifted to z in [0, 1])."""
    b = box.lifted()
    return b.lo_arr, b.hi_arr


def corners3(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(8, 3) corners of [lo, hi]."""
    idx = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool)
    return np.where(idx, hi, lo)


_BOX_NORMALS = np.concatenate([-np.eye(3), np.eye(3)])  # rows -x, -y, -z, +x, +y, +z


def box_planes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(6, 4) outward planes of the box [lo, hi]: rows -x <= -lo (0..2), x <= hi (3..5)."""
    return boxes_planes(np.asarray(lo, dtype=np.float64)[None], np.asarray(hi, np.float64)[None])[0]


def boxes_planes(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(n, 6, 4) :func:`box_planes` of n boxes ``[lo[i], hi[i]]`` ((n, 3) arrays)."""
    out = np.empty((len(lo), 6, 4))
    out[:, :, :3] = _BOX_NORMALS
    out[:, :3, 3] = -lo
    out[:, 3:, 3] = hi
    return out


def pair_seed(a: Box, b: Box, seed: int) -> int:
    """A 64-bit seed derived from the pair itself (not from call order)."""
    text = repr((a.lo, a.hi, b.lo, b.hi, int(seed))).encode()
    return int.from_bytes(hashlib.blake2b(text, digest_size=8).digest(), "little")


def hull_planes(points: np.ndarray, *, grow: float = 0.0) -> np.ndarray:
    """(k, 4) unit facet planes of conv(points), each pushed outward by ``max(grow, EPS)``
    (a convex polytope with its facet planes pushed out by g contains its g-neighbourhood).

    Degenerate inputs (points, flat boxes) are first spread by the margin along every axis, so
    the result is a full-dimensional polytope *containing* conv(points) grown by the margin.
    """
    pts = np.asarray(points, dtype=np.float64)
    g = max(grow, EPS)
    ext = pts.max(axis=0) - pts.min(axis=0)
    try:
        if np.min(ext) <= 1e3 * g:
            raise QhullError("flat")
        hull = ConvexHull(pts)
        eq = hull.equations
        planes = np.c_[eq[:, :3], -eq[:, 3] + g]
    except QhullError:
        spread = (corners3(-np.full(3, g), np.full(3, g))[:, None, :] + pts[None, :, :]).reshape(
            -1, 3
        )
        eq = ConvexHull(spread).equations
        planes = np.c_[eq[:, :3], -eq[:, 3]]
    planes = planes[np.unique(np.round(planes, 9), axis=0, return_index=True)[1]]
    planes[:, 3] += 1e-12 * (1.0 + np.abs(planes[:, 3]))  # round-off of the facet fit
    return planes


@dataclass(slots=True)
class Shaft:
    """The 64 corner segments and the hull of two 3D boxes.

    Attributes:
        alo, ahi, blo, bhi: (3,) float64 box corners.
        p, q: (64, 3) corner-to-corner segment endpoints.
        planes: (k, 4) facets of conv(A ∪ B) grown by ``EPS``.
        pts: (16, 3) the corners.
        lo, hi: (3,) hull bounds.
    """

    alo: np.ndarray
    ahi: np.ndarray
    blo: np.ndarray
    bhi: np.ndarray
    p: np.ndarray = field(init=False)
    q: np.ndarray = field(init=False)
    planes: np.ndarray = field(init=False)
    pts: np.ndarray = field(init=False)
    lo: np.ndarray = field(init=False)
    hi: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        ca, cb = corners3(self.alo, self.ahi), corners3(self.blo, self.bhi)
        self.p = np.repeat(ca, 8, axis=0)
        self.q = np.tile(cb, (8, 1))
        self.pts = np.concatenate([ca, cb])
        self.planes = hull_planes(self.pts, grow=EPS)
        self.lo = np.minimum(self.alo, self.blo)
        self.hi = np.maximum(self.ahi, self.bhi)


class BoxPair:
    """Two 3D boxes, their bounds and their 64 corner segments: :class:`Shaft` without the
    hull (for callers that need no facets; they degenerate for tiny sub-boxes).
    """

    __slots__ = ("alo", "ahi", "blo", "bhi", "p", "q", "lo", "hi")

    def __init__(self, *, alo: np.ndarray, ahi: np.ndarray, blo: np.ndarray, bhi: np.ndarray):
        self.alo, self.ahi, self.blo, self.bhi = alo, ahi, blo, bhi
        self.p = np.repeat(corners3(alo, ahi), 8, axis=0)
        self.q = np.tile(corners3(blo, bhi), (8, 1))
        self.lo, self.hi = np.minimum(alo, blo), np.maximum(ahi, bhi)


def pad_planes(planes_list: list[np.ndarray]) -> np.ndarray:
    """(c, k, 4) one padded row block per (k_i, 4) plane array (padding rows always hold)."""
    k = max((len(p) for p in planes_list), default=1)
    out = np.zeros((len(planes_list), k, 4))
    out[:, :, 3] = PAD_D
    for i, p in enumerate(planes_list):
        out[i, : len(p)] = p
    return out


def clip_params(p: np.ndarray, q: np.ndarray, planes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval [t0, t1] of each segment p + t (q - p), t in [0, 1], inside the planes.

    Args:
        p, q: (s, 3) segment endpoints.
        planes: (..., k, 4) planes; leading dimensions broadcast against the segments as
            (..., k, s).

    Returns:
        t0, t1 of shape (..., s); the segment meets the polytope iff t0 <= t1.
    """
    n = planes[..., :3]
    num = planes[..., 3][..., None] - np.einsum("...kj,sj->...ks", n, p)  # one BLAS-like pass
    den = np.einsum("...kj,sj->...ks", n, q - p)
    hit, t0, t1 = clip_interval(num, den, axis=-2)
    return t0, np.where(hit, t1, -np.inf)


def segments_meet(p: np.ndarray, q: np.ndarray, planes: np.ndarray, *, shrink: float) -> np.ndarray:
    """(..., s) bool: segment meets the polytope shrunk by ``shrink`` (proof of contact)."""
    pl = np.array(planes, dtype=np.float64, copy=True)
    pl[..., 3] -= shrink
    t0, t1 = clip_params(p, q, pl)
    return t0 <= t1


def segments_maybe_meet(
    p: np.ndarray, q: np.ndarray, planes: np.ndarray, *, grow: float
) -> np.ndarray:
    """(..., s) bool: False only if the segment misses the polytope grown by ``grow``."""
    pl = np.array(planes, dtype=np.float64, copy=True)
    pl[..., 3] += grow
    t0, t1 = clip_params(p, q, pl)
    return t0 <= t1


def tris_maybe_meet_box(tris: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(n,) bool separating-axis test of (n, 3, 3) triangles against the closed box [lo, hi].

    False only when a separating axis with a gap above round-off exists (callers grow the box by
    their margin first).
    """
    c = (lo + hi) / 2.0
    h = (hi - lo) / 2.0
    v = tris - c
    e = np.stack([v[:, 1] - v[:, 0], v[:, 2] - v[:, 1], v[:, 0] - v[:, 2]], axis=1)  # (n, 3, 3)
    tol = 1e-12 * (1.0 + np.abs(v).max(axis=(1, 2)))
    sep = np.zeros(len(tris), dtype=bool)
    # box face normals
    sep |= np.any((v.min(axis=1) > h + tol[:, None]) | (v.max(axis=1) < -h - tol[:, None]), axis=1)
    # triangle normal
    nrm = np.cross(e[:, 0], e[:, 1])
    dist = np.einsum("ij,ij->i", nrm, v[:, 0])
    rad = np.abs(nrm) @ h
    sep |= np.abs(dist) > rad + tol * (1.0 + np.abs(nrm).sum(axis=1))
    # nine edge cross products
    eye = np.eye(3)
    for i in range(3):
        for j in range(3):
            ax = np.cross(eye[i][None, :], e[:, j])  # (n, 3)
            pr = np.einsum("nkj,nj->nk", v, ax)
            r = np.abs(ax) @ h
            slack = tol * (1.0 + np.abs(ax).sum(axis=1))
            sep |= (pr.min(axis=1) > r + slack) | (pr.max(axis=1) < -r - slack)
    return ~sep


def tris_maybe_meet_hull(
    tris: np.ndarray,
    planes: np.ndarray,
    hull_pts: np.ndarray,
    *,
    edge_dirs: np.ndarray | None = None,
    gap: float = 0.0,
) -> np.ndarray:
    """(n,) bool separating-axis test of triangles against a convex hull: False only if an axis
    (a facet normal of the hull, the triangle's normal, or a cross product of a triangle edge with
    one of ``edge_dirs``, which must include the hull's edge directions) separates them by more
    than ``gap``.

    Args:
        tris: (n, 3, 3) triangles.
        planes: (k, 4) facet planes of the hull.
        hull_pts: (m, 3) points whose convex hull is the hull.
        edge_dirs: (e, 3) directions, or None to skip the edge-edge axes.
    """
    s = np.einsum("nvj,kj->nkv", tris, planes[:, :3]) - planes[None, :, 3, None]
    out = np.any(np.all(s > gap, axis=2), axis=1)
    nrm = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nn = np.linalg.norm(nrm, axis=1)
    ok = nn > 0
    nrm[ok] /= nn[ok, None]
    d = np.einsum("nj,nj->n", nrm, tris[:, 0])
    side = hull_pts @ nrm.T - d  # (m, n)
    tol = 1e-9 + gap
    out |= ok & (np.all(side > tol, axis=0) | np.all(side < -tol, axis=0))
    if edge_dirs is not None and len(edge_dirs) and (~out).any():
        idx = np.flatnonzero(~out)
        t = tris[idx]
        e = np.stack([t[:, 1] - t[:, 0], t[:, 2] - t[:, 1], t[:, 0] - t[:, 2]], axis=1)
        ax = np.cross(e[:, :, None, :], edge_dirs[None, None, :, :]).reshape(len(idx), -1, 3)
        norm = np.linalg.norm(ax, axis=2)
        good = norm > 1e-12
        ax = ax / np.where(good, norm, 1.0)[..., None]
        tp = ax @ t.transpose(0, 2, 1)  # (n, a, 3): BLAS, not einsum
        hp = ax @ hull_pts.T  # (n, a, m)
        sep = (tp.min(axis=2) > hp.max(axis=2) + tol) | (tp.max(axis=2) < hp.min(axis=2) - tol)
        out[idx] |= np.any(sep & good, axis=1)
    return ~out


def segment_crossings(p: np.ndarray, q: np.ndarray, tris: np.ndarray) -> np.ndarray | None:
    """Crossings of the segment p→q with each (n, 3, 3) triangle: (n,) bool, or None if any
    triangle is too close to call (segment near an edge, a vertex or the triangle's plane at an
    endpoint, or nearly parallel and near the plane).
    """
    d = q - p
    e1 = tris[:, 1] - tris[:, 0]
    e2 = tris[:, 2] - tris[:, 0]
    h = np.cross(d[None, :], e2)
    det = np.einsum("ij,ij->i", e1, h)
    scale = np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1) * np.linalg.norm(d)
    par = np.abs(det) <= 1e-9 * np.maximum(scale, 1e-300)
    s = p[None, :] - tris[:, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        u = np.einsum("ij,ij->i", s, h) * inv
        qv = np.cross(s, e1)
        v = (qv @ d) * inv
        t = np.einsum("ij,ij->i", e2, qv) * inv
    tau = 1e-7
    hit = (u > tau) & (v > tau) & (u + v < 1 - tau) & (t > tau) & (t < 1 - tau)
    miss = (u < -tau) | (v < -tau) | (u + v > 1 + tau) | (t < -tau) | (t > 1 + tau)
    # nearly parallel: a miss only if both endpoints are clearly on one side of the plane
    nrm = np.cross(e1, e2)
    nn = np.linalg.norm(nrm, axis=1)
    sp = np.einsum("ij,ij->i", nrm, p[None, :] - tris[:, 0]) / np.maximum(nn, 1e-300)
    sq = np.einsum("ij,ij->i", nrm, q[None, :] - tris[:, 0]) / np.maximum(nn, 1e-300)
    same_side = ((sp > EPS) & (sq > EPS)) | ((sp < -EPS) & (sq < -EPS))
    hit = np.where(par, False, hit) & ~same_side
    miss = np.where(par, same_side, miss | same_side)
    if not np.all(hit | miss):
        return None
    return hit


def unit_planes(planes: np.ndarray) -> np.ndarray:
    """Rows scaled to unit normals (zero rows left alone)."""
    n = np.linalg.norm(planes[:, :3], axis=1, keepdims=True)
    n[n == 0] = 1.0
    return planes / n
