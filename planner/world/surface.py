"""Open meshes (``closed = false``): the obstacle is the union of its closed triangles.

A surface has no inside: a point is in it only when it lies on a triangle, a segment is
blocked when it meets a triangle (the triangle slabs of :mod:`planner.world.exact`), and a
segment is *verified* blocked by a surface when it crosses one triangle transversally with a
margin (:func:`robust_crossing`). Pure numpy, vectorised over triangles; the triangles are
the 5-plane slabs of :func:`~planner.world.segments.triangle_slabs` (row 0 the triangle's
plane, rows 2-4 its outward in-plane edge planes, all unit).
"""

from __future__ import annotations

import numpy as np

from planner.world.segments import PlaneSet, points_in_cells

PAIRS = 4_000_000  # (point, triangle) pairs tested at once


def points_on_triangles(points: np.ndarray, slabs: PlaneSet) -> np.ndarray:
    """(n,) bool: each (n, 3) point lies on one of the closed triangles ``slabs`` (float64).

    Points are sorted along x and tested in chunks against the triangles whose bounds meet the
    chunk's bounds (bounded memory, no per-point Python loop).
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.zeros(len(pts), dtype=bool)
    if len(pts) == 0 or len(slabs) == 0:
        return out
    order = np.argsort(pts[:, 0], kind="stable")
    start, step = 0, 64
    while start < len(order):
        rows = order[start : start + step]
        chunk = pts[rows]
        idx = slabs.near(chunk.min(axis=0), chunk.max(axis=0))
        if len(idx) and len(rows) > 1 and len(rows) * len(idx) > PAIRS:
            step = max(1, step // 4)  # too many triangles near this chunk: smaller chunks
            continue
        for k in range(0, len(idx), PAIRS):
            sel = idx[k : k + PAIRS]
            out[rows] |= points_in_cells(chunk, slabs.planes[sel]).any(axis=1)
        start += len(rows)
        step = min(step * 2, 4096)
    return out


def robust_crossing(p: np.ndarray, q: np.ndarray, planes: np.ndarray, *, margin: float) -> bool:
    """The segment p->q ((3,) float64) crosses one triangle transversally with a margin: its
    endpoints lie farther than ``margin`` from the triangle's plane on opposite sides, and the
    crossing point lies inside the triangle by more than ``margin`` (all three edge planes).

    Args:
        planes: (m, 5, 4) triangle slabs near the segment.
    """
    if len(planes) == 0:
        return False
    n, d = planes[:, 0, :3], planes[:, 0, 3]
    sp, sq = n @ p - d, n @ q - d
    cross = ((sp > margin) & (sq < -margin)) | ((sp < -margin) & (sq > margin))
    if not cross.any():
        return False
    pl = planes[cross]
    t = sp[cross] / (sp[cross] - sq[cross])
    x = p[None, :] + t[:, None] * (q - p)[None, :]
    e = np.einsum("mkj,mj->mk", pl[:, 2:5, :3], x) - pl[:, 2:5, 3]
    return bool(np.any(np.all(e < -margin, axis=1)))
