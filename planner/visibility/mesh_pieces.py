"""Convex pieces of mesh solids: which closed shells of a mesh provably bound solid on their own.

A mesh solid is the closed set "on a triangle, or winding number w != 0" (``World.contains``,
``World.segment_blocked``). A mesh may hold several shells (edge-connected components of its
triangles): disjoint parts, shells nested in shells, inward-oriented cavities, touching or
overlapping parts. A convex shell C is used as an exact piece only when every point of its
polytope P (the intersection of its face halfspaces) provably lies in the solid. The proof
(``docs/visibility.md``, "Mesh pieces"), for x in int(P) off every triangle:

1. w = w_C + sum of w_S over the other shells S (the winding number is additive).
2. w_C(x) >= 1: C is closed (every directed edge is matched by its reverse), so w_C is an
   integer off C; x lies strictly inside every face plane of C, so every face subtends a
   positive solid angle from x and w_C(x) > 0.
3. w_S >= 0 everywhere off S for a "positive" shell S: closed, with a point c strictly inside
   every face plane. A ray from x directed away from c can only leave S (meeting a face f with
   u·n_f < 0 would put x outside f's plane, yet n_f·x < n_f·c < d_f), so w_S(x) counts exits.
4. R = the faces of all other shells (a closed chain: the mesh and the positive shells are
   closed). If no triangle of R meets int(P'), P' = P eroded by mu (each plane pulled in by mu),
   w_R is constant on the connected set int(P'), equal to w_R at C's centroid c, an integer.
   With w_R(c) >= 0, steps 1-3 give w >= 1 on int(P'); points on a triangle are solid anyway,
   and P' is the closure of int(P'), so P' lies in the solid.

The piece returned is P' (planes pulled in by mu; mu = 0 unless a triangle of R touches P within
the round-off tolerance). Its ``vertices`` are C's vertices: their hull contains P'.

Shell crossing (:func:`shell_crossing`), a proof that needs no solid at all: for a closed,
positive, convex shell C, if every segment A→B meets P shrunk by EPS (the 64 corner segments
do) and all of A (or all of B) lies outside the box of C's vertices, then every segment meets
C's triangles: w_C >= 1 at the point m where it meets int(P) (step 2), w_C = 0 at its endpoint
outside conv(C), and w_C is locally constant off C, so the part between them crosses C. This
keeps proofs through hollow shells (walls of a room seen from outside) without treating them
as solid.
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from planner.core.geometry import ConvexPiece
from planner.visibility.geom import EPS, segments_meet
from planner.world.segments import winding_numbers

WINDING_SLACK = 0.25  # a computed winding number this close to an integer is that integer
MAX_PAIRS = 50_000_000  # point-plane pairs one convexity or separation test may evaluate


def shells(faces: np.ndarray) -> list[np.ndarray]:
    """Face indices of each edge-connected component of the (m, 3) triangles."""
    nf = len(faces)
    if nf == 0:
        return []
    e = np.sort(np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1), axis=2)
    _, inv = np.unique(e.reshape(-1, 2), axis=0, return_inverse=True)
    ne = int(inv.max()) + 1
    g = coo_matrix(
        (np.ones(3 * nf), (np.repeat(np.arange(nf), 3), nf + inv.ravel())),
        shape=(nf + ne, nf + ne),
    )
    _, comp = connected_components(g, directed=False)
    comp = comp[:nf]
    order = np.argsort(comp, kind="stable")
    cuts = np.flatnonzero(np.diff(comp[order])) + 1
    return np.split(order, cuts)


def closed_chain(faces: np.ndarray) -> bool:
    """Every directed edge (u, v) of the triangles occurs as often as (v, u): the boundary of
    the oriented 2-chain is zero (its winding number is an integer off the surface).
    """
    if len(faces) == 0:
        return True
    d = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    fwd, nf = np.unique(d, axis=0, return_counts=True)
    back, nb = np.unique(d[:, ::-1], axis=0, return_counts=True)
    return fwd.shape == back.shape and np.array_equal(fwd, back) and np.array_equal(nf, nb)


def face_planes(verts: np.ndarray, f: np.ndarray, area_tol: float) -> np.ndarray | None:
    """(m, 4) unit face planes (outward by the winding), or None if a face is degenerate."""
    a, b, c = verts[f[:, 0]], verts[f[:, 1]], verts[f[:, 2]]
    n = np.cross(b - a, c - a)
    nn = np.linalg.norm(n, axis=1)
    if np.any(nn <= area_tol):
        return None
    n /= nn[:, None]
    return np.c_[n, np.einsum("ij,ij->i", n, a)]


def inside_planes(pts: np.ndarray, planes: np.ndarray, tol: float) -> bool:
    """Every point satisfies every plane within ``tol`` (in chunks, stopping at the first
    failure); False, conservatively, when there are more than ``MAX_PAIRS`` pairs.
    """
    if len(pts) * len(planes) > MAX_PAIRS:
        return False
    step = max(1, 1_000_000 // max(len(pts), 1))
    for k in range(0, len(planes), step):
        pl = planes[k : k + step]
        if np.any(pts @ pl[:, :3].T - pl[:, 3] > tol):
            return False
    return True


def _shrink_needed(
    tris: np.ndarray, planes: np.ndarray, verts: np.ndarray, *, tol: float
) -> float | None:
    """The least mu >= 0 such that no triangle meets int(P eroded by mu), P = the planes'
    polytope (contained in conv(verts)), from two kinds of separating planes: a face plane of P
    with the triangle beyond it, or the triangle's plane with all of verts on one side. None if
    some triangle needs more than ``tol`` (it may enter P).
    """
    if len(tris) == 0:
        return 0.0
    if len(tris) * (len(planes) + len(verts)) > MAX_PAIRS:
        return None
    s = np.einsum("nvj,kj->nkv", tris, planes[:, :3]) - planes[None, :, 3, None]
    need = np.maximum(-s.min(axis=2), 0.0).min(axis=1)  # (n,) best face plane
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    nn = np.linalg.norm(n, axis=1)
    ok = nn > 0
    n[ok] /= nn[ok, None]
    side = verts @ n.T - np.einsum("nj,nj->n", n, tris[:, 0])  # (V, n)
    own = np.minimum(np.maximum(-side.min(axis=0), 0.0), np.maximum(side.max(axis=0), 0.0))
    need = np.where(ok, np.minimum(need, own), need)
    worst = float(need.max())
    return worst if worst <= tol else None


def convex_components(sol) -> list[ConvexPiece]:
    """Convex pieces of a mesh solid that provably lie in it (module docstring)."""
    faces = np.asarray(sol.faces, dtype=np.int64)
    verts = np.asarray(sol.vertices, dtype=np.float64)
    if len(faces) == 0:
        return []
    m = _Mesh(verts, faces)
    if not m.closed.all():
        return []  # no integer winding numbers: prove nothing
    out = []
    for k in np.flatnonzero(m.convex):
        piece = m.piece(int(k), sol.index)
        if piece is not None:
            out.append(piece)
    return out


def surface_shells(sol) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The closed, positive, convex shells of a mesh solid as (face planes, lo, hi): their
    polytopes and vertex bounds, for :func:`shell_crossing`.
    """
    faces = np.asarray(sol.faces, dtype=np.int64)
    if len(faces) == 0:
        return []
    m = _Mesh(np.asarray(sol.vertices, dtype=np.float64), faces)
    out = []
    for k in np.flatnonzero(m.convex):
        v = m.verts[np.unique(faces[m.parts[k]])]
        planes = m.planes[k]
        assert planes is not None  # convex shells have face planes
        out.append((planes, v.min(axis=0), v.max(axis=0)))
    return out


def shell_crossing(ctx, sh) -> tuple[bool, int]:
    """Shell-crossing proof (module docstring) over ``ctx.shells`` (padded planes ``planes``,
    bounds ``lo``, ``hi``) for the shaft ``sh``. Returns (proved, shells tested).
    """
    planes, lo, hi = ctx.shells
    if len(planes) == 0:
        return False, 0
    near = np.all((lo <= sh.hi) & (hi >= sh.lo), axis=1)
    outside_a = np.any((sh.ahi < lo - EPS) | (sh.alo > hi + EPS), axis=1)
    outside_b = np.any((sh.bhi < lo - EPS) | (sh.blo > hi + EPS), axis=1)
    cand = np.flatnonzero(near & (outside_a | outside_b))
    if len(cand) == 0:
        return False, 0
    hit = segments_meet(sh.p, sh.q, planes[cand], shrink=EPS).all(axis=-1)
    return bool(hit.any()), len(cand)


class _Mesh:
    """Shells of a mesh with their classification (closed, positive, convex) and bounds."""

    def __init__(self, verts: np.ndarray, faces: np.ndarray) -> None:
        self.verts, self.faces = verts, faces
        self.tol = 1e-9 * (1.0 + float(np.abs(verts).max()))
        self.parts = shells(faces)
        self.shell_of = np.empty(len(faces), dtype=np.int64)
        for k, idx in enumerate(self.parts):
            self.shell_of[idx] = k
        self.tris = verts[faces]
        self.tlo, self.thi = self.tris.min(axis=1), self.tris.max(axis=1)
        n = len(self.parts)
        self.lo = np.array([self.tlo[idx].min(axis=0) for idx in self.parts])
        self.hi = np.array([self.thi[idx].max(axis=0) for idx in self.parts])
        self.closed = np.zeros(n, dtype=bool)
        self.positive = np.zeros(n, dtype=bool)
        self.convex = np.zeros(n, dtype=bool)
        self.planes: list[np.ndarray | None] = []
        for k, idx in enumerate(self.parts):
            f = faces[idx]
            self.closed[k] = closed_chain(f)
            pl = face_planes(verts, f, 1e-12) if self.closed[k] else None
            self.planes.append(pl)
            if pl is None:
                continue
            v = verts[np.unique(f)]
            self.positive[k] = bool(np.all(v.mean(axis=0) @ pl[:, :3].T - pl[:, 3] < -2 * self.tol))
            self.convex[k] = self.positive[k] and inside_planes(v, pl, self.tol)

    def piece(self, k: int, index: int) -> ConvexPiece | None:
        """Shell k as a piece if it passes the rule: every other shell either provably misses
        the interior of P' (it is counted in the winding number W at the centroid c) or is
        positive (it only adds); W must be at least 1. Shells whose bounds miss P or c are
        separated from P, and add 0 at c.
        """
        pl = self.planes[k]
        assert pl is not None
        v = self.verts[np.unique(self.faces[self.parts[k]])]
        lo, hi = v.min(axis=0), v.max(axis=0)
        c = v.mean(axis=0)
        near = np.flatnonzero(np.all((self.tlo < hi) & (self.thi > lo), axis=1))
        near = near[self.shell_of[near] != k]
        mu = 0.0
        skip = set()
        for j in np.unique(self.shell_of[near]):
            need = _shrink_needed(self.tris[near[self.shell_of[near] == j]], pl, v, tol=self.tol)
            if need is None:
                if not self.positive[j]:
                    return None  # a cavity or a non-convex shell may lie inside
                skip.add(int(j))
            else:
                mu = max(mu, need)
        around = np.flatnonzero(np.all((self.lo <= c) & (self.hi >= c), axis=1))
        counted = [self.parts[j] for j in around if int(j) not in skip]
        w = float(winding_numbers(c[None], self.verts, self.faces[np.concatenate(counted)])[0])
        if abs(w - round(w)) > WINDING_SLACK or round(w) < 1:
            return None  # inside a cavity of the other shells, or too close to call
        planes = pl[np.unique(np.round(pl, 9), axis=0, return_index=True)[1]].copy()
        planes[:, 3] -= mu
        return ConvexPiece(vertices=v, planes=planes, solid=index)
