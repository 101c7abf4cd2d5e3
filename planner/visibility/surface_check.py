"""Exact re-proof, for ``check``, that open surfaces block every segment between two boxes.

The argument is the parity shield, decided in exact rational arithmetic (every float64 is a
rational number; :class:`fractions.Fraction` computes with it without round-off): no prover
code decides any of its conditions (a float separating-axis test shared with the provers only
*chooses* the candidate sets S). For boxes A, B and H = conv(A ∪ B), let S be the triangles of one open mesh
whose bounds meet H's bounds, and ∂S the edges that an odd number of triangles of S use (the
mod-2 boundary of S as a chain). If

1. no triangle of S meets A or B (exact separating-axis tests),
2. no edge of ∂S meets H (an exact separating plane per edge: edges of triangles left out of S
   lie outside H's bounds already),
3. one segment p→q (p in A, q in B) crosses S *generically* (through triangle interiors,
   endpoints off every triangle plane it crosses) an odd number of times (exact orientation
   predicates),

then every segment from A to B meets S. Proof: any segment σ from A to B can be moved to p→q
through segments from A to B (move each endpoint along a straight path in its box); they all lie
in H. The mod-2 intersection number of a moving segment with the 2-chain S changes only when an
endpoint crosses S (excluded by 1) or the segment crosses ∂S (excluded by 2, the segments lie
in H). So every generic segment from A to B crosses S an odd number of times, and a segment
missing S (zero crossings, generic) cannot exist. S is part of the obstacle: OCCLUDED.
A single triangle and a flat patch are special cases (their boundary is their rim).
"""

from __future__ import annotations

import contextlib
from fractions import Fraction

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError

from planner.visibility.geom import hull_planes, tris_maybe_meet_hull

ORIENT_ERR = 1e-14  # relative error bound of a float64 3x3 determinant (Shewchuk's is 7.8e-16)
MAX_EXACT = 4096  # exact triangle or edge tests per shield attempt before giving up
SEGMENT_TRIES = 4
MAX_PARTS = 8  # edge-connected components tried as S after the whole near set


def _q(v) -> list[Fraction]:
    return [Fraction(float(x)) for x in v]


def _sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _orient(a, b, c, d) -> int:  # noqa: PLR0917 (the orientation predicate of 4 points)
    """Exact sign of det[b - a, c - a, d - a]."""
    v = _dot(_cross(_sub(b, a), _sub(c, a)), _sub(d, a))
    return (v > 0) - (v < 0)


def _orient_float(a, b, c, d) -> tuple[np.ndarray, np.ndarray]:  # noqa: PLR0917
    """Float64 det[b - a, c - a, d - a] of broadcast (..., 3) points, and a bound on its error
    (``ORIENT_ERR`` times the permanent: the sum of the absolute values of the six products).
    """
    u, v, w = b - a, c - a, d - a
    det = np.einsum("...i,...i->...", np.cross(u, v), w)
    au, av = np.abs(u), np.abs(v)
    perm_uv = au[..., [1, 2, 0]] * av[..., [2, 0, 1]] + au[..., [2, 0, 1]] * av[..., [1, 2, 0]]
    perm = np.einsum("...i,...i->...", perm_uv, np.abs(w))
    return det, ORIENT_ERR * perm + 1e-300


def _crossing(p, q, tri) -> int:
    """Exact: 1 generic crossing of p->q with the triangle, 0 no contact, -1 not generic."""
    a, b, c = (_q(v) for v in tri)
    sp, sq = _orient(a, b, c, p), _orient(a, b, c, q)
    if sp * sq > 0:
        return 0
    if sp == 0 and sq == 0:
        return -1  # coplanar
    if sp == 0 or sq == 0:
        return 0  # touches the plane only at an endpoint, which is on no triangle (1.)
    e = (_orient(p, q, a, b), _orient(p, q, b, c), _orient(p, q, c, a))
    if min(e) < 0 < max(e):
        return 0
    if 0 in e:
        return -1  # through an edge or a vertex
    return 1


def _parity(p: np.ndarray, q: np.ndarray, tris: np.ndarray) -> int | None:
    """Generic crossings of p->q with the (m, 3, 3) triangles mod 2, or None if not generic."""
    lo, hi = np.minimum(p, q), np.maximum(p, q)
    near = np.all((tris.min(axis=1) <= hi) & (tris.max(axis=1) >= lo), axis=1)
    t = tris[near]
    if len(t) == 0:
        return 0
    a, b, c = t[:, 0], t[:, 1], t[:, 2]
    sp, ep = _orient_float(a, b, c, p)
    sq, eq = _orient_float(a, b, c, q)
    apart = ((sp > ep) & (sq > eq)) | ((sp < -ep) & (sq < -eq))  # surely one side: no contact
    pos = np.zeros(len(t), dtype=bool)
    neg = np.zeros(len(t), dtype=bool)
    for x, y in ((a, b), (b, c), (c, a)):  # the line surely passes beside the triangle
        e, err = _orient_float(p, q, x, y)
        pos |= e > err
        neg |= e < -err
    todo = np.flatnonzero(~(apart | (pos & neg)))
    if len(todo) > MAX_EXACT:
        return None
    pq, qq = _q(p), _q(q)
    count = 0
    for k in todo:
        r = _crossing(pq, qq, t[k])
        if r < 0:
            return None
        count += r
    return count % 2


def _box_interval(u, lo, hi) -> tuple[Fraction, Fraction]:
    mn = sum((min(u[k] * lo[k], u[k] * hi[k]) for k in range(3)), Fraction(0))
    mx = sum((max(u[k] * lo[k], u[k] * hi[k]) for k in range(3)), Fraction(0))
    return mn, mx


def tri_misses_box(tri: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> bool:
    """Exact: the closed triangle (3, 3) and the closed box [lo, hi] are disjoint (complete
    separating-axis test: the box axes, the triangle normal, edge x axis cross products).
    """
    if np.any(tri.max(axis=0) < lo) or np.any(tri.min(axis=0) > hi):
        return True
    v = [_q(x) for x in tri]
    lq, hq = _q(lo), _q(hi)
    edges = [_sub(v[1], v[0]), _sub(v[2], v[1]), _sub(v[0], v[2])]
    axes = [_cross(edges[0], edges[1])]
    eye = [[Fraction(int(i == k)) for i in range(3)] for k in range(3)]
    axes += [_cross(e, x) for e in edges for x in eye]
    for u in axes:
        if not any(u):
            continue
        proj = [_dot(u, x) for x in v]
        mn, mx = _box_interval(u, lq, hq)
        if max(proj) < mn or min(proj) > mx:
            return True
    return False


def _hull_axes(pts: np.ndarray, e0: np.ndarray, e1: np.ndarray) -> np.ndarray:
    """Float candidate normals of a plane separating conv(pts) from the segment e0-e1: the
    hull's facet normals, the segment direction crossed with every direction between two
    points, and the axes (chosen in float; only an exact verification counts).
    """
    d = e1 - e0
    i, j = np.triu_indices(len(pts), 1)
    dirs = np.concatenate([pts[j] - pts[i], np.eye(3)])
    axes = [np.eye(3), np.cross(d, dirs)]
    with contextlib.suppress(QhullError, ValueError):  # a flat hull: the other axes do
        axes.append(ConvexHull(pts).equations[:, :3])
    out = np.concatenate(axes)
    nn = np.linalg.norm(out, axis=1)
    return out[nn > 1e-12 * (1.0 + nn.max())]


def edge_misses_hull(pts: np.ndarray, e0: np.ndarray, e1: np.ndarray) -> bool:
    """Exact: the closed segment e0-e1 misses conv(pts) ((k, 3) points): a float candidate
    normal u with u·x < u·e for every hull point x and both ends (or >), verified exactly.
    """
    axes = _hull_axes(pts, e0, e1)
    px = pts @ axes.T  # (k, c)
    ex = np.stack([e0 @ axes.T, e1 @ axes.T])  # (2, c)
    scale = 1.0 + np.abs(px).max(axis=0)
    gap = np.maximum(ex.min(axis=0) - px.max(axis=0), px.min(axis=0) - ex.max(axis=0)) / scale
    qp = [_q(x) for x in pts]
    qe = [_q(e0), _q(e1)]
    for k in np.argsort(-gap)[:3]:
        if gap[k] <= 0:
            break
        u = _q(axes[k])
        hp = [_dot(u, x) for x in qp]
        he = [_dot(u, x) for x in qe]
        if max(hp) < min(he) or min(hp) > max(he):
            return True
    return False


def shield(world, face_idx: np.ndarray, pair: tuple) -> bool:
    """Exact parity shield (module docstring) with S = the triangles ``face_idx`` of one open
    mesh (world face indices: the triangles whose bounds meet the bounds of A ∪ B), else S =
    those of them that may meet H, else one of the latter's edge-connected components (the
    largest ``MAX_PARTS``), else one triangle crossed by the centre segment. Any set of triangles may serve as S (how it is chosen is no part of
    the proof): the edges it shares with triangles left out belong to its boundary and are
    tested like any other.
    """
    if len(face_idx) == 0:
        return False
    alo, ahi, blo, bhi = pair
    if _shield(world, face_idx, pair):
        return True
    near = face_idx[_near_hull(world, face_idx, pair)]  # a choice, not a proof
    if len(near) == 0:
        return False
    parts = [np.arange(len(near))] if len(near) < len(face_idx) else []
    comps = _components(world.faces[near])
    if len(comps) > 1:
        parts += sorted(comps, key=len, reverse=True)[:MAX_PARTS]
    tris = np.asarray(world.vertices, dtype=np.float64)[world.faces[near]]
    parts += [np.array([k]) for k in _crossed(tris, (alo + ahi) / 2, (blo + bhi) / 2)]
    return any(_shield(world, near[part], pair) for part in parts)


def _crossed(tris: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Indices of the (at most ``MAX_PARTS``) triangles that p->q crosses in float: single
    triangles to try as S (a flat occluder). A choice only.
    """
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    sp, sq = _orient_float(a, b, c, p)[0], _orient_float(a, b, c, q)[0]
    e = np.stack([_orient_float(p, q, x, y)[0] for x, y in ((a, b), (b, c), (c, a))])
    hit = (sp * sq < 0) & (np.all(e > 0, axis=0) | np.all(e < 0, axis=0))
    return np.flatnonzero(hit)[:MAX_PARTS]


def _near_hull(world, face_idx: np.ndarray, pair: tuple) -> np.ndarray:
    """(n,) bool: the triangle may meet H grown by 2e-6 m (a float separating-axis test), to
    choose S from; the choice is no part of the proof.
    """
    alo, ahi, blo, bhi = pair
    pts = np.concatenate([_corners(alo, ahi), _corners(blo, bhi)])
    tris = np.asarray(world.vertices, dtype=np.float64)[world.faces[face_idx]]
    dirs = np.concatenate([np.eye(3), np.repeat(pts[:8], 8, axis=0) - np.tile(pts[8:], (8, 1))])
    return tris_maybe_meet_hull(tris, hull_planes(pts, grow=2e-6), pts, edge_dirs=dirs, gap=2e-6)


def _components(faces: np.ndarray) -> list[np.ndarray]:
    """Positions of the edge-connected components of the (m, 3) triangles."""
    nf = len(faces)
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, inv = np.unique(e, axis=0, return_inverse=True)
    rows = np.tile(np.arange(nf), 3)
    g = coo_matrix((np.ones(3 * nf), (rows, nf + inv.ravel())), shape=(nf + inv.max() + 1,) * 2)
    _, comp = connected_components(g, directed=False)
    comp = comp[:nf]
    return [np.flatnonzero(comp == c) for c in np.unique(comp)]


def _shield(world, face_idx: np.ndarray, pair: tuple) -> bool:
    """:func:`shield` for S = the triangles ``face_idx`` exactly."""
    alo, ahi, blo, bhi = pair
    tris = np.asarray(world.vertices, dtype=np.float64)[world.faces[face_idx]]
    for lo, hi in ((alo, ahi), (blo, bhi)):  # 1. S misses A and B
        near = np.flatnonzero(np.all((tris.min(axis=1) <= hi) & (tris.max(axis=1) >= lo), axis=1))
        if len(near) > MAX_EXACT or not all(tri_misses_box(tris[k], lo, hi) for k in near):
            return False
    hlo, hhi = np.minimum(alo, blo), np.maximum(ahi, bhi)
    f = world.faces[face_idx]  # 2. the mod-2 boundary misses H
    e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
    uniq, cnt = np.unique(e, axis=0, return_counts=True)
    odd = uniq[cnt % 2 == 1]
    ev = np.asarray(world.vertices, dtype=np.float64)[odd]  # (k, 2, 3)
    meets = np.all((ev.min(axis=1) <= hhi) & (ev.max(axis=1) >= hlo), axis=1)
    pts = np.concatenate([_corners(alo, ahi), _corners(blo, bhi)])
    todo = np.flatnonzero(meets)
    if len(todo) > MAX_EXACT:
        return False
    if not all(edge_misses_hull(pts, ev[j, 0], ev[j, 1]) for j in todo):
        return False
    for k in range(SEGMENT_TRIES):  # 3. one generic segment crosses S an odd number of times
        f_a, f_b = _fractions(k)
        p = np.clip(alo + f_a * (ahi - alo), alo, ahi)
        q = np.clip(blo + f_b * (bhi - blo), blo, bhi)
        par = _parity(p, q, tris)
        if par is not None:
            return par == 1
    return False


def _corners(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    idx = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool)
    return np.where(idx, hi, lo)


def _fractions(k: int) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic interior points of the boxes (unit-cube coordinates) for try k."""
    table = [
        (0.5, 0.5, 0.5),
        (0.3711, 0.6129, 0.4523),
        (0.6917, 0.2843, 0.5531),
        (0.4139, 0.7351, 0.2687),
    ]
    return np.array(table[k]), np.array(table[(k + 1) % len(table)])
