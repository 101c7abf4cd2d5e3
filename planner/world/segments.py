"""Float64 kernels for exact segment tests: plane sets, Cyrus-Beck clipping, triangle slabs,
generalized winding numbers. Pure numpy; shapes are documented per function.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.core.geometry import ConvexPiece
from planner.core.pieces import PAD_D, stack_pieces


@dataclass(frozen=True, slots=True, kw_only=True)
class PlaneSet:
    """Convex cells as padded plane arrays, for vectorised clipping.

    Attributes:
        planes: (n, k, 4) float64 rows (nx, ny, nz, d), cell = {x : n·x <= d}; padding rows are
            (0, 0, 0, PAD_D).
        lo, hi: (n, 3) float64 axis-aligned bounds of each cell.
        solid: (n,) int64 solid index of each cell.
    """

    planes: np.ndarray = field(repr=False)
    lo: np.ndarray = field(repr=False)
    hi: np.ndarray = field(repr=False)
    solid: np.ndarray = field(repr=False)

    def __len__(self) -> int:
        return int(self.planes.shape[0])

    @classmethod
    def empty(cls) -> PlaneSet:
        return cls(
            planes=np.zeros((0, 1, 4)),
            lo=np.zeros((0, 3)),
            hi=np.zeros((0, 3)),
            solid=np.zeros(0, dtype=np.int64),
        )

    @classmethod
    def of_pieces(cls, pieces: Sequence[ConvexPiece]) -> PlaneSet:
        """The pieces' planes and bounds (vectorised for ``PieceArray`` parts)."""
        if not len(pieces):
            return cls.empty()
        planes, lo, hi, solid = stack_pieces(pieces)
        return cls(planes=planes, lo=lo, hi=hi, solid=solid)

    @classmethod
    def concat(cls, sets: list[PlaneSet]) -> PlaneSet:
        sets = [s for s in sets if len(s)]
        if not sets:
            return cls.empty()
        k = max(s.planes.shape[1] for s in sets)
        padded = []
        for s in sets:
            extra = np.zeros((len(s), k - s.planes.shape[1], 4))
            extra[:, :, 3] = PAD_D
            padded.append(np.concatenate([s.planes, extra], axis=1))
        return cls(
            planes=np.concatenate(padded),
            lo=np.concatenate([s.lo for s in sets]),
            hi=np.concatenate([s.hi for s in sets]),
            solid=np.concatenate([s.solid for s in sets]),
        )

    def near(self, lo: np.ndarray, hi: np.ndarray, pad: float = 0.0) -> np.ndarray:
        """Indices of cells whose bounds (grown by ``pad``) meet the closed box [lo, hi]."""
        a, b = self.lo, self.hi  # column by column: much faster than np.all over axis 1
        m = (a[:, 0] - pad <= hi[0]) & (a[:, 1] - pad <= hi[1]) & (a[:, 2] - pad <= hi[2])
        m &= (b[:, 0] + pad >= lo[0]) & (b[:, 1] + pad >= lo[1]) & (b[:, 2] + pad >= lo[2])
        return np.flatnonzero(m)


def triangle_slabs(vertices: np.ndarray, faces: np.ndarray, solid: int) -> PlaneSet:
    """Each non-degenerate triangle as a zero-thickness convex cell (5 planes).

    Rows: the triangle plane, its negation (bit-exact negation, so a crossing gives
    t_enter == t_exit), and three in-plane edge planes with outward normals. Offsetting all
    five by ``m`` gives a superset of the triangle's m-neighbourhood; by ``0`` exactly the
    closed triangle.
    """
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    n = np.cross(b - a, c - a)
    nn = np.linalg.norm(n, axis=1)
    scale = np.maximum(np.linalg.norm(b - a, axis=1), np.linalg.norm(c - a, axis=1))
    ok = nn > 1e-12 * np.maximum(scale, 1e-300) ** 2
    a, b, c, n, nn = a[ok], b[ok], c[ok], n[ok], nn[ok]
    n = n / nn[:, None]
    d = np.einsum("ij,ij->i", n, a)
    rows = [np.concatenate([n, d[:, None]], 1), np.concatenate([-n, -d[:, None]], 1)]
    for p, q in ((a, b), (b, c), (c, a)):
        e = np.cross(q - p, n)
        e = e / np.linalg.norm(e, axis=1, keepdims=True)
        rows.append(np.concatenate([e, np.einsum("ij,ij->i", e, p)[:, None]], 1))
    planes = np.stack(rows, axis=1)
    t = tri[ok]
    return PlaneSet(
        planes=planes, lo=t.min(1), hi=t.max(1), solid=np.full(len(planes), solid, dtype=np.int64)
    )


def clip(
    p: np.ndarray, d: np.ndarray, planes: np.ndarray, *, offset: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cyrus-Beck clip of closed segments against closed convex cells: the one exact kernel.

    Segment ``p + t d``, t in [0, 1], against the cell ``{x : n·x <= d_plane + offset}``; the
    leading dimensions of the segments and the cells broadcast, so one call clips one segment
    against many cells, row i against cell i, or every segment against every cell.

    Args:
        p, d: (..., 3) float64 start points and directions (``q - p``).
        planes: (..., k, 4) float64 rows (nx, ny, nz, d_plane); padding rows (0, 0, 0, PAD_D).
        offset: added to every plane's d (> 0 grows, < 0 shrinks a cell).

    Returns:
        (hit, t0, t1) of the broadcast leading shape: hit (bool) when the segment meets the
        cell, and the parameter interval [t0, t1] of the part inside it (meaningful where hit).

    >>> cube = np.array([[[-1, 0, 0, 0], [1, 0, 0, 1], [0, -1, 0, 0], [0, 1, 0, 1],
    ...                   [0, 0, -1, 0], [0, 0, 1, 1]]], dtype=float)
    >>> hit, t0, t1 = clip(np.array([-1.0, 0.5, 0.5]), np.array([4.0, 0.0, 0.0]), cube)
    >>> bool(hit[0]), float(t0[0]), float(t1[0])
    (True, 0.25, 0.5)
    """
    normals = planes[..., :3]
    num = planes[..., 3] + offset - (normals @ p[..., :, None])[..., 0]
    den = (normals @ d[..., :, None])[..., 0]
    return clip_interval(num, den)


def clip_interval(
    num: np.ndarray, den: np.ndarray, axis: int = -1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Cyrus-Beck step itself, for callers that lay out the plane products their own way.

    Args:
        num: ``d_plane - n·p`` per plane (>= 0: the start point satisfies the plane).
        den: ``n·(q - p)`` per plane, same shape.
        axis: the planes' axis (reduced).

    Returns:
        (hit, t0, t1) as for :func:`clip`.
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    enter = np.where(den < 0, t, -np.inf).max(axis=axis, initial=-np.inf)
    leave = np.where(den > 0, t, np.inf).min(axis=axis, initial=np.inf)
    parallel_ok = np.all((den != 0) | (num >= 0), axis=axis)  # parallel rows: p must satisfy
    t0 = np.maximum(enter, 0.0)
    t1 = np.minimum(leave, 1.0)
    return parallel_ok & (t0 <= t1), t0, t1


def clip_segment(
    p: np.ndarray, q: np.ndarray, planes: np.ndarray, *, offset: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`clip` of one closed segment p->q ((3,) float64) against (n, k, 4) cells.

    Returns:
        (hit, t0, t1), each (n,).
    """
    return clip(p, q - p, planes, offset=offset)


def segment_hits(p: np.ndarray, q: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """(m,) bool: closed segment p[i]->q[i] ((m, 3) float64) meets closed cell planes[i].

    Row-aligned :func:`clip` at offset 0 (planes (m, k, 4)): the batched exact segment test
    behind ``World.segments_blocked_exact`` and the run-time monitor's occluder proofs.
    """
    return clip(p, q - p, planes)[0]


def points_in_cells(points: np.ndarray, planes: np.ndarray, offset: float = 0.0) -> np.ndarray:
    """(n, m) bool: point i satisfies every plane of cell j (offset added to d)."""
    val = np.einsum("nd,mkd->nmk", points, planes[..., :3]) - planes[None, :, :, 3]
    return np.all(val <= offset, axis=-1)


def winding_numbers(
    points: np.ndarray, vertices: np.ndarray, faces: np.ndarray, *, chunk: int = 2_000_000
) -> np.ndarray:
    """(n,) float64 generalized winding numbers (Jacobson et al. 2013) of (n, 3) points.

    1 inside a closed outward mesh, 0 outside, 1/2 on a face (-1 if inward-oriented).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    out = np.zeros(len(pts))
    if len(tri) == 0 or len(pts) == 0:
        return out
    step = max(1, chunk // len(tri))
    for s in range(0, len(pts), step):
        x = pts[s : s + step, None, None, :]
        v = tri[None] - x  # (c, m, 3, 3)
        a, b, c = v[:, :, 0], v[:, :, 1], v[:, :, 2]
        la, lb, lc = (np.linalg.norm(w, axis=-1) for w in (a, b, c))
        det = np.einsum("...i,...i->...", a, np.cross(b, c))
        den = (
            la * lb * lc
            + np.einsum("...i,...i->...", a, b) * lc
            + np.einsum("...i,...i->...", b, c) * la
            + np.einsum("...i,...i->...", c, a) * lb
        )
        out[s : s + step] = np.arctan2(det, den).sum(axis=1) / (2 * np.pi)
    return out
