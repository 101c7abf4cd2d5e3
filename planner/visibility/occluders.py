"""Sound OCCLUDED proofs for a box pair: convex occluder, heightfield curtain, parity shield.

Each test returns True only with a proof that every segment from A to B meets an obstacle
(closed sets). See ``docs/visibility.md`` for the arguments and measured costs.

- convex occluder: a closed convex set C meets every segment A→B iff it meets the 64 segments
  between their corners (if a segment pq misses C, a plane strictly separates pq from C; the
  open side contains a corner of A and a corner of B, and their segment misses C). C is an
  obstacle piece shrunk by ``EPS`` or a terrain column under the minimum height of a patch.
- curtain: grid squares of a heightfield over which the shaft H = conv(A ∪ B) lies strictly
  below the terrain are "closed"; a segment's ground track is a connected path through
  8-connected squares, so if A's and B's squares fall in different open components, every
  segment passes under the terrain somewhere.
- parity: a patch S of the obstacle surface with its boundary outside H, touching neither A nor
  B: the crossing number mod 2 of a segment with S is the same for every generic segment A→B,
  so one generic segment crossing S an odd number of times proves every segment meets S.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from planner.visibility.context import Context
from planner.visibility.geom import (
    EPS,
    PAD_D,
    BoxPair,
    Shaft,
    boxes_planes,
    clip_params,
    pad_planes,
    segment_crossings,
    segments_maybe_meet,
    tris_maybe_meet_box,
    tris_maybe_meet_hull,
)
from planner.world.terrain import Heightfield

MAX_SPLIT_SAMPLES = 256  # samples and candidate occluders scored when choosing a split
MAX_SPLIT_OCCLUDERS = 192


# ---------------------------------------------------------------- convex occluder


def _blocks_all(planes: np.ndarray, sh: Shaft, *, shrink: float) -> np.ndarray:
    """(c,) bool: each padded convex set (c, k, 4), shrunk by ``shrink``, meets all 64 segments."""
    if len(planes) == 0:
        return np.zeros(0, dtype=bool)
    # cheap prefilter on the four main diagonals, then all 64 on the survivors
    pl = planes.copy()
    pl[..., 3] -= shrink
    idx = np.array([0, 63, 7 * 8 + 0, 0 * 8 + 7])
    t0, t1 = clip_params(sh.p[idx], sh.q[idx], pl)
    keep = np.all(t0 <= t1, axis=1)
    out = np.zeros(len(planes), dtype=bool)
    if keep.any():
        t0, t1 = clip_params(sh.p, sh.q, pl[keep])
        out[np.flatnonzero(keep)] = np.all(t0 <= t1, axis=1)
    return out


def terrain_columns(ctx: Context, sh: Shaft | BoxPair) -> list[np.ndarray]:
    """Boxes (as (6, 4) planes) inside the terrain solid that cross the shaft: for each
    heightfield, slabs one and two grid squares wide across the main horizontal direction of
    A→B, spanning the hull's other horizontal extent, from the solid's bottom up to the minimum
    surface height over the slab.
    """
    out: list[np.ndarray] = []
    d = (sh.blo + sh.bhi - sh.alo - sh.ahi) / 2.0
    axis = 0 if abs(d[0]) >= abs(d[1]) else 1
    other = 1 - axis
    for hf in ctx.heightfields:
        fp = hf.footprint
        lo2 = np.maximum(sh.lo[:2], fp.lo_arr)
        hi2 = np.minimum(sh.hi[:2], fp.hi_arr)
        if np.any(lo2 >= hi2):
            continue
        sl = hf.cells_overlapping(lo2, hi2)
        if sl is None:
            continue
        rows, cols = sl
        cm = hf.cell_min[sl]  # (rows j, cols i)
        if axis == 0:
            line, start, step, origin = cm.min(axis=0), cols.start, hf.dx, hf.x0
            o_lo, o_hi = hf.y0 + rows.start * hf.dy, hf.y0 + rows.stop * hf.dy
        else:
            line, start, step, origin = cm.min(axis=1), rows.start, hf.dy, hf.y0
            o_lo, o_hi = hf.x0 + cols.start * hf.dx, hf.x0 + cols.stop * hf.dx
        for width in (1, 2):
            if len(line) < width:
                continue
            mins = np.min(
                np.stack([line[k : len(line) - width + 1 + k] for k in range(width)]), axis=0
            )
            ks = np.flatnonzero(~(mins <= max(sh.lo[2], hf.zbot) + 2 * EPS))
            lo, hi = np.empty((len(ks), 3)), np.empty((len(ks), 3))
            lo[:, axis] = origin + (start + ks) * step
            hi[:, axis] = origin + (start + ks + width) * step
            lo[:, other], hi[:, other] = o_lo, o_hi
            lo[:, 2], hi[:, 2] = hf.zbot, mins[ks]
            out.extend(boxes_planes(lo, hi))
    return out


def candidate_pieces(ctx: Context, sh: Shaft | BoxPair) -> np.ndarray:
    """Indices of the pieces whose bounds meet the shaft's bounds."""
    if not len(ctx.pieces):
        return np.zeros(0, dtype=np.int64)
    return ctx.piece_index.query(sh.lo, sh.hi, EPS)


def blocker_matrix(ctx: Context, sh: Shaft, *, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """(s', c) bool: segment i meets candidate occluder j (pieces near the shaft, then terrain
    columns), each shrunk by ``EPS``, for the first ``MAX_SPLIT_SAMPLES`` segments. Used to
    choose splits, never as a proof.
    """
    if len(p) > MAX_SPLIT_SAMPLES:  # bounded memory: (samples, occluders, planes) arrays
        p, q = p[:MAX_SPLIT_SAMPLES], q[:MAX_SPLIT_SAMPLES]
    cand = candidate_pieces(ctx, sh)
    if len(cand) > MAX_SPLIT_OCCLUDERS:  # the pieces nearest the shaft's axis
        c0 = (sh.alo + sh.ahi) / 2.0
        ax = (sh.blo + sh.bhi) / 2.0 - c0
        cen = (ctx.piece_lo[cand] + ctx.piece_hi[cand]) / 2.0 - c0
        t = np.clip(cen @ ax / max(float(ax @ ax), 1e-12), 0.0, 1.0)
        dist = np.linalg.norm(cen - t[:, None] * ax, axis=1)
        cand = cand[np.argsort(dist, kind="stable")[:MAX_SPLIT_OCCLUDERS]]
    sets = [ctx.piece_planes[cand]]
    cols = terrain_columns(ctx, sh)
    if cols:
        sets.append(pad_planes(cols))
    sets = [x for x in sets if len(x)]
    if not sets:
        return np.zeros((len(p), 0), dtype=bool)
    k = max(x.shape[1] for x in sets)
    planes = np.concatenate(
        [np.pad(x, ((0, 0), (0, k - x.shape[1]), (0, 0)), constant_values=0.0) for x in sets]
    )
    planes[np.all(planes == 0, axis=2), 3] = PAD_D
    planes = planes.copy()
    planes[..., 3] -= EPS
    t0, t1 = clip_params(p, q, planes)
    return (t0 <= t1).T


def convex_occluder(ctx: Context, sh: Shaft) -> tuple[bool, int]:
    """A single convex piece (or terrain column) blocks all 64 corner segments.

    Returns:
        (proved, number of candidate occluders tested).
    """
    cand = candidate_pieces(ctx, sh)
    tests = len(cand)
    if len(cand) and _blocks_all(ctx.piece_planes[cand], sh, shrink=EPS).any():
        return True, tests
    cols = terrain_columns(ctx, sh)
    tests += len(cols)
    if cols and _blocks_all(pad_planes(cols), sh, shrink=EPS).any():
        return True, tests
    return False, tests


# ---------------------------------------------------------------- heightfield curtain


def curtain(ctx: Context, sh: Shaft) -> tuple[bool, int]:
    """Heightfield curtain test (module docstring). Returns (proved, heightfields tested)."""
    up = sh.planes[sh.planes[:, 2] > 1e-9]
    tests = 0
    for hf in ctx.heightfields:
        if sh.lo[2] < hf.zbot + 2 * EPS or len(up) == 0:
            continue
        fp = hf.footprint
        lo2 = np.maximum(sh.lo[:2], fp.lo_arr)
        hi2 = np.minimum(sh.hi[:2], fp.hi_arr)
        if np.any(lo2 > hi2):
            continue
        sl = hf.cells_overlapping(lo2, hi2)
        if sl is None:
            continue
        tests += 1
        js, is_ = np.arange(sl[0].start, sl[0].stop), np.arange(sl[1].start, sl[1].stop)
        xs0 = hf.x0 + is_ * hf.dx
        ys0 = hf.y0 + js * hf.dy
        # upper bound of H's height over each square: min over upper facets of the max over
        # the square's corners of the facet plane's height
        zb = np.full((len(js), len(is_)), np.inf)
        for nx_, ny_, nz_, d_ in up:
            zx = np.maximum(-nx_ * xs0, -nx_ * (xs0 + hf.dx))
            zy = np.maximum(-ny_ * ys0, -ny_ * (ys0 + hf.dy))
            z = (d_ + zy[:, None] + zx[None, :]) / nz_
            zb = np.minimum(zb, z)
        closed = zb < hf.cell_min[sl] - 2 * EPS
        open_ = ~closed
        lab, _ = ndimage.label(open_, structure=np.ones((3, 3), dtype=int))
        border = np.zeros_like(open_)
        if sl[0].start == 0:
            border[0, :] = True
        if sl[0].stop == hf.ny - 1:
            border[-1, :] = True
        if sl[1].start == 0:
            border[:, 0] = True
        if sl[1].stop == hf.nx - 1:
            border[:, -1] = True
        outside = set(np.unique(lab[border & open_]).tolist()) - {0}

        ca = _components(hf, sl, lab, outside=outside, lo=sh.alo, hi=sh.ahi)
        cb = _components(hf, sl, lab, outside=outside, lo=sh.blo, hi=sh.bhi)
        if not (ca & cb):
            return True, tests
    return False, tests


def _components(
    hf: Heightfield, sl: tuple[slice, slice], lab: np.ndarray, *, outside: set[int], lo, hi
) -> set[int]:
    """Open components (labels in the window ``sl``) under the box's footprint; -1 = outside."""
    s: set[int] = set()
    fp = hf.footprint
    if not fp.contains_box(type(fp).of(lo[:2], hi[:2])):
        s.add(-1)
    c = hf.cells_overlapping(lo[:2], hi[:2])
    if c is not None:
        jj = np.arange(c[0].start, c[0].stop)
        ii = np.arange(c[1].start, c[1].stop)
        jj = jj[(jj >= sl[0].start) & (jj < sl[0].stop)] - sl[0].start
        ii = ii[(ii >= sl[1].start) & (ii < sl[1].stop)] - sl[1].start
        if len(jj) and len(ii):
            s |= set(np.unique(lab[np.ix_(jj, ii)]).tolist()) - {0}
    if s & outside:
        s.add(-1)
    if -1 in s:
        s |= outside
    return s


# ---------------------------------------------------------------- parity shield


def parity(ctx: Context, sh: Shaft, rng: np.random.Generator) -> tuple[bool, int]:
    """Parity shield test (module docstring). Returns (proved, 1 if attempted else 0)."""
    if len(ctx.tris) == 0:
        return False, 0
    m = np.all((ctx.tri_lo <= sh.hi + 2 * EPS) & (ctx.tri_hi >= sh.lo - 2 * EPS), axis=1)
    cand = np.flatnonzero(m)
    if len(cand) == 0:
        return False, 0
    dirs = np.concatenate([np.eye(3), sh.q - sh.p])
    cand = cand[
        tris_maybe_meet_hull(ctx.tris[cand], sh.planes, sh.pts, edge_dirs=dirs, gap=2 * EPS)
    ]
    if len(cand) == 0:
        return False, 1
    # a generic segment between interior points of A and B, crossing numbers per triangle
    hits = None
    for _ in range(8):
        p = sh.alo + (0.25 + 0.5 * rng.random(3)) * (sh.ahi - sh.alo)
        q = sh.blo + (0.25 + 0.5 * rng.random(3)) * (sh.bhi - sh.blo)
        hits = segment_crossings(p, q, ctx.tris[cand])
        if hits is not None:
            break
    if hits is None or not hits.any():
        return False, 1
    # edge-connected components of the gathered patch (faces linked through shared edges)
    fe = ctx.face_edges[cand]
    nf = len(cand)
    ue, einv = np.unique(fe.ravel(), return_inverse=True)
    rows = np.repeat(np.arange(nf), 3)
    cols = nf + einv
    g = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(nf + len(ue), nf + len(ue)))
    _, comp = connected_components(g, directed=False)
    fcomp = comp[:nf]
    odd = np.bincount(fcomp[hits], minlength=comp.max() + 1) % 2 == 1
    agrow = (sh.alo - 2 * EPS, sh.ahi + 2 * EPS)
    bgrow = (sh.blo - 2 * EPS, sh.bhi + 2 * EPS)
    for c in np.flatnonzero(odd):
        sel = np.flatnonzero(fcomp == c)
        tris = ctx.tris[cand[sel]]
        if tris_maybe_meet_box(tris, *agrow).any() or tris_maybe_meet_box(tris, *bgrow).any():
            continue
        # boundary of the patch: edges used an odd number of times by its faces
        cnt = np.bincount(fe[sel].ravel(), minlength=len(ctx.edges))
        bnd = np.flatnonzero(cnt % 2 == 1)
        if len(bnd):
            ev = ctx.verts[ctx.edges[bnd]]
            if segments_maybe_meet(ev[:, 0], ev[:, 1], sh.planes, grow=EPS).any():
                continue
        return True, 1
    return False, 1
