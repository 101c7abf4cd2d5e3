"""Flat occluders of open meshes: one triangle of a surface blocks every segment A→B.

Proof (``docs/visibility.md``, "Open meshes"). Let T be a closed triangle in the plane
Π = {x : s(x) = 0}, s(x) = n·x - d, and A, B boxes with s > 0 on A and s < 0 on B (or the
reverse). A segment from p in A to q in B meets Π exactly once, at

    x(p, q) = (s(p) q - s(q) p) / (s(p) - s(q)).

Write p = Σ λ_i a_i over A's corners (λ_i >= 0, Σ λ_i = 1). As s is affine,
(s(p) - s(q)) x(p, q) = Σ λ_i (s(a_i) - s(q)) x(a_i, q), so x(p, q) = Σ μ_i x(a_i, q) with
μ_i = λ_i (s(a_i) - s(q)) / (s(p) - s(q)) >= 0 and Σ μ_i = 1; the same step in q gives
x(a_i, q) in conv_j x(a_i, b_j). Hence x(p, q) lies in the convex hull of the 64 corner
crossings x(a_i, b_j), and if those lie in T (convex), every segment A→B meets T, which is
part of the obstacle: OCCLUDED. Both conditions are necessary as well: a corner pair on one
side of Π, or a corner crossing outside T, is a segment that misses T.

In float64 the test asks for margins: every corner at least ``EPS`` + round-off from Π on its
side, and every corner crossing inside T's three edge planes by ``EPS`` plus a bound on the
round-off of the crossing point (it grows as the corners approach Π). ``check`` re-proves
these labels by an exact, independent argument (:mod:`planner.visibility.surface_check`).
"""

from __future__ import annotations

import numpy as np

from planner.visibility.geom import EPS, corners3
from planner.world.segments import PlaneSet

MAX_FLAT = 20_000  # candidate triangles tested at once (bounded memory)
ROUND = 1e-15  # relative round-off of a float64 dot product, generously


def flat_blocks(slabs: PlaneSet, idx: np.ndarray, pair: tuple) -> np.ndarray:
    """(len(idx),) bool: triangle ``slabs[idx[k]]`` blocks every segment from box A to box B
    (module docstring), with margins.

    Args:
        slabs: triangles as 5-plane slabs (row 0 the unit plane, rows 2-4 the edge planes).
        idx: (c,) candidate indices.
        pair: (alo, ahi, blo, bhi), the (3,) float64 corners of the boxes A and B.
    """
    alo, ahi, blo, bhi = pair
    out = np.zeros(len(idx), dtype=bool)
    if len(idx) == 0:
        return out
    ca, cb = corners3(alo, ahi), corners3(blo, bhi)
    scale = 1.0 + float(np.abs(np.concatenate([ca, cb])).max())
    for k in range(0, len(idx), MAX_FLAT):
        sel = idx[k : k + MAX_FLAT]
        out[k : k + len(sel)] = _flat_blocks(slabs.planes[sel], ca, cb, scale=scale)
    return out


def _flat_blocks(planes: np.ndarray, ca: np.ndarray, cb: np.ndarray, *, scale: float) -> np.ndarray:
    n, d = planes[:, 0, :3], planes[:, 0, 3]
    tol = ROUND * (scale + np.abs(d)) * 8  # round-off of one signed distance (and of n, d)
    sa = ca @ n.T - d  # (8, c)
    sb = cb @ n.T - d
    up = (sa.min(axis=0) > EPS + tol) & (sb.max(axis=0) < -EPS - tol)
    down = (sa.max(axis=0) < -EPS - tol) & (sb.min(axis=0) > EPS + tol)
    ok = np.flatnonzero(up | down)
    out = np.zeros(len(planes), dtype=bool)
    if len(ok) == 0:
        return out
    # necessary (the lemma): the centre segment's crossing lies in T; a cheap filter
    pc, qc = ca.mean(axis=0), cb.mean(axis=0)
    spc, sqc = pc @ n[ok].T - d[ok], qc @ n[ok].T - d[ok]
    xc = pc + (spc / (spc - sqc))[:, None] * (qc - pc)
    e = planes[ok, 2:5]
    ok = ok[np.all(np.einsum("ckj,cj->ck", e[..., :3], xc) - e[..., 3] <= EPS, axis=1)]
    if len(ok) == 0:
        return out
    sp = np.repeat(sa[:, ok], 8, axis=0)  # (64, c'): corner pairs (i, j) as in Shaft
    sq = np.tile(sb[:, ok], (8, 1))
    p, q = np.repeat(ca, 8, axis=0), np.tile(cb, (8, 1))
    den = sp - sq  # |den| > 2 EPS
    t = sp / den
    x = p[:, None, :] + t[..., None] * (q - p)[:, None, :]  # (64, c', 3)
    length = np.linalg.norm(q - p, axis=1)[:, None]
    err = length * (2 * tol[ok][None, :] + 4 * ROUND) / np.abs(den) + 4 * ROUND * scale
    e = planes[ok, 2:5]  # (c', 3, 4)
    val = np.einsum("ckj,scj->sck", e[..., :3], x) - e[None, :, :, 3]  # (64, c', 3)
    inside = np.all(val < -(EPS + err + tol[ok][None, :])[..., None], axis=2)
    out[ok] = inside.all(axis=0)
    return out


def flat_occluder(ctx, sh) -> tuple[bool, int]:
    """A single surface triangle near the shaft ``sh`` blocks all segments (module docstring).

    Returns:
        (proved, candidate triangles tested).
    """
    slabs = ctx.world.surface_slabs
    if len(slabs) == 0:
        return False, 0
    idx = slabs.near(sh.lo, sh.hi)
    if len(idx) == 0:
        return False, 0
    return bool(flat_blocks(slabs, idx, (sh.alo, sh.ahi, sh.blo, sh.bhi)).any()), len(idx)
