"""Proofs that no sub-box of a cell can ever be FULL for a target box (refinement pruning).

A positive ``visible`` literal over a cell above max depth stays *open* in the optimistic
problem while some sub-cell might still be labelled FULL. :func:`never_full` proves that none
can, so the literal is final without splitting the cell down to max depth.

**Vertex lemma.** Let C and T be boxes and O a compact convex set. If some point p of C has
conv({p} ∪ T) disjoint from O, then some *vertex* of C has too. (The two compact convex sets
are strictly separated by a plane w·x = b with w·x > b on conv({p} ∪ T) and w·x < b on O; the
vertex q of C maximising w·x has w·q >= w·p > b, so conv({q} ∪ T), whose points are convex
combinations of q and points of T, lies on the side w·x > b too.)

Contrapositive, the proof used here: if for *one* convex piece O inside the obstacles every
vertex q of C has a segment from q to a point of T that meets O (proven with a margin), then
every point p of C has conv({p} ∪ T) meeting O. Any sub-box C' of C contains such a point p
and conv(C' ∪ T) ⊇ conv({p} ∪ T), so conv(C' ∪ T) meets an obstacle: the hull test
(``World.hull_free``, Proposition 1) can never label (C', T) FULL. (conv({q} ∪ T) is the union
of the segments from q to T, so a segment to one point of T that meets O is a witness.)

The convex pieces are the world's convex obstacles, the exact convex components of its meshes
and boxes inside the terrain solid (the same sets the OCCLUDED proofs use); each is shrunk by
``EPS`` before the segment test, so a contact is never claimed from round-off.
"""

from __future__ import annotations

import numpy as np

from planner.core.geometry import Box
from planner.visibility.context import Context
from planner.visibility.geom import EPS, BoxPair, clip_params, corners3, lift_box, pad_planes
from planner.visibility.occluders import terrain_columns


def _target_points(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(9, 3) the corners and the centre of a box: the ends of the witness segments."""
    return np.concatenate([corners3(lo, hi), ((lo + hi) / 2.0)[None, :]])


def never_full(ctx: Context, cell: Box, target: Box) -> bool:
    """True only if no sub-box of ``cell`` can be FULL for ``target`` (module docstring).

    Args:
        ctx: the world's visibility context.
        cell: the robot's cell.
        target: the region (or other cell) the literal is about.

    Returns:
        True when one convex piece meets a segment from every vertex of ``cell`` to
        ``target``; False means "not proven" (the literal stays open).
    """
    alo, ahi = lift_box(cell)
    blo, bhi = lift_box(target)
    sh = BoxPair(alo=alo, ahi=ahi, blo=blo, bhi=bhi)  # bounds only: no hull needed
    verts, ends = corners3(alo, ahi), _target_points(blo, bhi)
    p = np.repeat(verts, len(ends), axis=0)  # (8 * 9, 3): every vertex to every target point
    q = np.tile(ends, (len(verts), 1))
    # a cheap filter before the segment tests (necessary for the proof): an occluder's
    # bounds meet the bounds of conv({v} ∪ T) for every vertex v iff they meet this box (per
    # axis, the min over v of max(v, bhi) is max(alo, bhi), the max over v of min(v, blo) is
    # min(ahi, blo))
    qlo, qhi = np.minimum(ahi, blo), np.maximum(alo, bhi)
    if len(ctx.pieces):
        keep = ctx.piece_index.query(qlo, qhi)
        if _one_piece_meets_all(ctx.piece_planes[keep], p, q, n_verts=len(verts)):
            return True
    if qlo[2] > ctx.terrain_top:  # no terrain column reaches the box (none would be kept)
        return False
    cols = terrain_columns(ctx, sh)  # only when no obstacle piece gave the proof
    if cols:
        planes = pad_planes(cols)  # boxes: rows -x <= -lo (0..2) and x <= hi (3..5)
        lo, hi = -planes[:, :3, 3], planes[:, 3:6, 3]
        keep = np.all((lo <= qhi) & (hi >= qlo), axis=1)
        if _one_piece_meets_all(planes[keep], p, q, n_verts=len(verts)):
            return True
    return False


def _one_piece_meets_all(planes: np.ndarray, p: np.ndarray, q: np.ndarray, *, n_verts: int) -> bool:
    """Whether one piece (its half-spaces shrunk by EPS) meets, for every vertex, a segment
    from it to a target point (segments ``p[i] -> q[i]``, vertex-major).
    """
    if not len(planes):
        return False
    pl = planes.copy()
    pl[..., 3] -= EPS
    per = len(p) // n_verts
    for v in range(n_verts):  # the pieces still in the running, one vertex at a time
        seg = slice(v * per, (v + 1) * per)
        t0, t1 = clip_params(p[seg], q[seg], pl)  # (pieces, segments of this vertex)
        pl = pl[np.any(t0 <= t1, axis=1)]
        if not len(pl):
            return False
    return True
