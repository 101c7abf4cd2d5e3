r"""The ``paper`` method: Algorithm 1 as written (hull, decomposition graph, LP, NLP).

1. FULL iff ``World.hull_free``.
2. Convex freespace decomposition of H \ W, H = conv(A⁺ ∪ B⁺) (boxes grown by EPS): H is cut
   by the facet planes of every convex obstacle piece that may meet it (a BSP; each piece is
   shrunk by EPS first and cells within ``TOL`` of its inside are dropped, so a dropped cell
   lies inside the obstacle). Cells that touch at all (shared facet, edge or vertex; tested
   conservatively) are adjacent. No path from a cell meeting A to a cell meeting B => OCCLUDED
   ("bsp-graph"): every segment A→B lies in H, and the kept cells cover H minus the obstacles.
   Obstacles without convex pieces (meshes; open meshes have none at all), or pieces left out
   at the cell cap, are ignored: that only enlarges the free space, so it stays sound.
3. Linear relaxation, eq. (2)-(3): along a path c0..ck, a generic segment p→q (p in A ∩ c0,
   q in B ∩ ck) crosses each separating plane n_i in its direction: n_i·(q - p) > 0. The LP
   maximises s with n_i·(q - p) >= s (the strict inequality as s > LP_EPS); paths are searched
   depth first and a prefix whose LP fails prunes every extension (its LP is a relaxation of
   theirs); the paper's pair constraints (3) for (c_i, c_j) are checked on complete paths.
   Every path infeasible, with the enumeration complete => OCCLUDED ("lp").
4. Nonlinear program, eq. (4)-(5) (SLSQP) on surviving paths: p in A, q in B and one point per
   shared facet on p→q inside the facet. A candidate is verified (``verify_free``) and paired
   with a verified blocked segment => PARTIAL ("nlp"). Otherwise UNKNOWN.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linprog, minimize

from planner.core.geometry import Box
from planner.visibility import witness
from planner.visibility.context import Context
from planner.visibility.geom import (
    EPS,
    box_planes,
    corners3,
    hull_planes,
    lift_box,
    pair_seed,
    unit_planes,
)
from planner.visibility.labels import Label, Status
from planner.visibility.polytope import Poly, clip_polygon, polygon_area, separated, split

TOL = 1e-9  # classification tolerance, metres (above float64 round-off, below any feature)
LP_EPS = 1e-9  # "> 0" of eq. (2) as ">= LP_EPS" (see docs/visibility.md, known gaps)
MAX_CELLS = 600
MAX_PIECES = 200


class Decomposition:
    """BSP cells of H minus the convex pieces, their adjacency and the cells meeting A and B."""

    def __init__(self, ctx: Context, *, alo, ahi, blo, bhi) -> None:
        pts = np.concatenate([corners3(alo, ahi), corners3(blo, bhi)])
        self.hull = unit_planes(hull_planes(pts, grow=EPS))
        lo, hi = pts.min(axis=0) - 1.0, pts.max(axis=0) + 1.0
        cell = Poly.box(lo, hi)
        for pl in self.hull:
            below, _ = split(cell, pl, TOL)
            if below is None:  # pragma: no cover - H is never empty
                raise RuntimeError("empty hull")
            cell = below
        self.complete = True
        self.cells = self._cut([cell], ctx, pts)
        self.verts = [c.vertices for c in self.cells]
        n = len(self.cells)
        sep = self._separations()
        self.adj: list[list[int]] = [
            list(np.flatnonzero(~sep[i] & (np.arange(n) != i))) for i in range(n)
        ]
        ga = (alo - EPS, ahi + EPS)
        gb = (blo - EPS, bhi + EPS)
        self.start = [i for i in range(n) if self._meets_box(i, *ga)]
        self.goal = set(i for i in range(n) if self._meets_box(i, *gb))
        self.box_a, self.box_b = ga, gb

    def _separations(self) -> np.ndarray:
        """(n, n) bool: a facet plane of cell i or of cell j has every vertex of the other
        beyond TOL (the cells are disjoint); False means they may touch.
        """
        n = len(self.cells)
        if n == 0:
            return np.zeros((0, 0), dtype=bool)
        lo = np.array([v.min(axis=0) for v in self.verts])
        hi = np.array([v.max(axis=0) for v in self.verts])
        near = np.all(
            (lo[:, None, :] <= hi[None, :, :] + TOL) & (hi[:, None, :] >= lo[None, :, :] - TOL),
            axis=2,
        )
        out = ~near  # disjoint bounds: separated by an axis plane (beyond TOL)
        for i, c in enumerate(self.cells):
            js = np.flatnonzero(near[i])
            allv = np.concatenate([self.verts[j] for j in js])
            starts = np.cumsum([0] + [len(self.verts[j]) for j in js[:-1]])
            sv = allv @ c.planes[:, :3].T - c.planes[:, 3]  # (N, k)
            low = np.minimum.reduceat(sv, starts, axis=0)  # min over each cell's vertices
            out[i, js] |= np.any(low > TOL, axis=1)
        return out | out.T

    def _cut(self, cells: list[Poly], ctx: Context, pts: np.ndarray) -> list[Poly]:
        sh_lo, sh_hi = pts.min(axis=0), pts.max(axis=0)
        cand: list[int] = []
        if len(ctx.pieces):
            cand = ctx.piece_index.query(sh_lo, sh_hi, EPS).tolist()
        # pieces that a facet plane of H separates from H cannot cut it
        keep = []
        for k in cand:
            v = ctx.pieces[k].vertices
            s = v @ self.hull[:, :3].T - self.hull[:, 3]
            if not np.any(np.all(s > TOL, axis=0)):
                keep.append(k)
        # nearest to the axis A→B first, so a cap leaves out the least relevant pieces
        c0 = (pts[:8].mean(axis=0), pts[8:].mean(axis=0))
        axis = c0[1] - c0[0]
        L = max(float(axis @ axis), 1e-12)

        def dist(k: int) -> float:
            c = ctx.pieces[k].vertices.mean(axis=0)
            t = np.clip((c - c0[0]) @ axis / L, 0.0, 1.0)
            return float(np.linalg.norm(c - (c0[0] + t * axis)))

        keep.sort(key=dist)
        if len(keep) > MAX_PIECES:
            keep, self.complete = keep[:MAX_PIECES], False
        for k in keep:
            planes = unit_planes(np.asarray(ctx.pieces[k].planes, dtype=np.float64))
            pv = ctx.pieces[k].vertices
            out: list[Poly] = []
            for c in cells:
                if separated(c.vertices, c.planes, vj=pv, pj=planes, tol=TOL):
                    out.append(c)
                    continue
                rest: Poly | None = c
                for pl in planes:
                    assert rest is not None
                    inside, outside = split(rest, pl, TOL)
                    if outside is not None:
                        out.append(outside)
                    rest = inside
                    if rest is None:
                        break
            cells = out
            if len(cells) > MAX_CELLS:
                self.complete = False
                break
        return cells

    def _meets_box(self, i: int, lo: np.ndarray, hi: np.ndarray) -> bool:
        return not separated(
            self.verts[i], self.cells[i].planes, vj=corners3(lo, hi), pj=box_planes(lo, hi), tol=TOL
        )

    def connected(self) -> bool:
        seen = set(self.start)
        stack = list(self.start)
        while stack:
            i = stack.pop()
            if i in self.goal:
                return True
            for j in self.adj[i]:
                if j not in seen:
                    seen.add(j)
                    stack.append(j)
        return False

    def crossing(self, i: int, j: int) -> np.ndarray | None:
        """The plane (n, d) separating cell i (n·x <= d) from cell j (n·x >= d), if any."""
        pi, pj = self.cells[i].planes, self.cells[j].planes
        for row in pi:
            hit = np.all(np.abs(pj + row) <= 1e-12 * (1 + np.abs(row)), axis=1)
            if hit.any():
                return row
        return None


def _lp(dec: Decomposition, path: list[int], planes_dir: list[np.ndarray], *, final: bool) -> bool:
    """Eq. (2)-(3) for the segment p→q along ``path``: True if strictly feasible."""
    rows, rhs = [], []
    for n0, n1, n2, d in dec.cells[path[0]].planes:
        rows.append([n0, n1, n2, 0, 0, 0, 0])
        rhs.append(d)
    if final:
        for n0, n1, n2, d in dec.cells[path[-1]].planes:
            rows.append([0, 0, 0, n0, n1, n2, 0])
            rhs.append(d)
    for n in planes_dir:
        rows.append([n[0], n[1], n[2], -n[0], -n[1], -n[2], 1.0])
        rhs.append(0.0)
    return _solve(rows, rhs, box_p=dec.box_a, box_q=dec.box_b)


def _solve(rows, rhs, *, box_p, box_q) -> bool:
    bounds: list[tuple[float | None, float | None]] = [
        (float(box_p[0][k]), float(box_p[1][k])) for k in range(3)
    ]
    bounds += [(float(box_q[0][k]), float(box_q[1][k])) for k in range(3)]
    bounds.append((None, 1.0))
    res = linprog(
        np.array([0, 0, 0, 0, 0, 0, -1.0]),
        A_ub=np.array(rows),
        b_ub=np.array(rhs),
        bounds=bounds,
        method="highs",
    )
    if res.status == 2:
        return False
    if res.status != 0:
        return True  # undecided by the solver: assume feasible (sound)
    return -float(res.fun) > LP_EPS


def _pair_lps(dec: Decomposition, path: list[int], dirs: list[np.ndarray], *, limit: int) -> bool:
    """The paper's (3) for pairs (c_i, c_j), j >= i + 2: o in c_i, o + v in c_j, v·n >= s."""
    k = 0
    big = (np.full(3, -1e9), np.full(3, 1e9))
    for i in range(len(path)):
        for j in range(i + 2, len(path)):
            if k >= limit:
                return True
            k += 1
            rows, rhs = [], []
            for n0, n1, n2, d in dec.cells[path[i]].planes:
                rows.append([n0, n1, n2, 0, 0, 0, 0])
                rhs.append(d)
            for n0, n1, n2, d in dec.cells[path[j]].planes:
                rows.append([0, 0, 0, n0, n1, n2, 0])
                rhs.append(d)
            for n in dirs:
                rows.append([n[0], n[1], n[2], -n[0], -n[1], -n[2], 1.0])
                rhs.append(0.0)
            if not _solve(rows, rhs, box_p=big, box_q=big):
                return False
    return True


def _search(dec: Decomposition, max_lp: int) -> tuple[list[list[int]], bool, int]:
    """Depth-first enumeration of simple paths with LP pruning.

    Returns:
        (LP-feasible complete paths (at most 8 kept), whether the enumeration finished, LPs).
    """
    alive: list[list[int]] = []
    count = 0
    stack: list[tuple[list[int], list[np.ndarray]]] = [([s], []) for s in reversed(dec.start)]
    while stack:
        path, dirs = stack.pop()
        if count >= max_lp:
            return alive, False, count
        count += 1
        last = path[-1]
        if not _lp(dec, path, dirs, final=False):
            continue
        if last in dec.goal:
            count += 1
            if _lp(dec, path, dirs, final=True) and _pair_lps(dec, path, dirs, limit=6):
                if len(alive) < 8:
                    alive.append(path)
                else:
                    return alive, False, count  # a line of sight is likely: stop early
        for j in reversed(dec.adj[last]):
            if j in path:
                continue
            pl = dec.crossing(last, j)
            stack.append((path + [j], dirs + ([pl[:3]] if pl is not None else [])))
    return alive, True, count


def _nlp(
    dec: Decomposition, path: list[int], *, alo, ahi, blo, bhi
) -> tuple[np.ndarray, np.ndarray] | None:
    """Eq. (4)-(5) with SLSQP: a segment through the shared facets of ``path``."""
    facets = _shared_facets(dec, path)
    if facets is None:
        return None
    k = len(facets)
    inset = 1e-4 * max(float(np.max(ahi - alo)), float(np.max(bhi - blo)), 1.0)
    p0 = (alo + ahi) / 2.0
    q0 = (blo + bhi) / 2.0
    x0 = np.concatenate([p0, q0, np.linspace(0.0, 1.0, k + 2)[1:-1]])
    cents = [f.mean(axis=0) for _, f in facets]
    bounds = _inset_bounds(alo, ahi, inset) + _inset_bounds(blo, bhi, inset) + [(0.0, 1.0)] * k

    def obj(x):
        return sum(float(np.sum((_facet_point(x, m) - c) ** 2)) for m, c in enumerate(cents))

    res = minimize(
        obj,
        x0,
        method="SLSQP",
        bounds=bounds,
        constraints=_facet_constraints(facets, cents, inset=inset),
        options={"maxiter": 100, "ftol": 1e-10},
    )
    return res.x[:3], res.x[3:6]


def _shared_facets(dec: Decomposition, path: list[int]) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """(plane, polygon) of the facet shared by each consecutive pair of ``path``; None when a
    pair shares none of positive area.
    """
    facets = []
    for i, j in zip(path, path[1:]):
        pl = dec.crossing(i, j)
        if pl is None:
            return None
        face = next(
            (
                v
                for row, v in dec.cells[i].faces
                if np.allclose(dec.cells[i].planes[row], pl, atol=1e-12)
            ),
            None,
        )
        if face is None:
            return None
        f = clip_polygon(face, dec.cells[j].planes, TOL)
        if f is None or polygon_area(f) <= 1e-12:
            return None
        facets.append((pl, f))
    return facets


def _facet_constraints(facets, cents, *, inset: float) -> list[dict]:
    """SLSQP constraints: the segment's m-th point (parameter x[6 + m]) lies on facet m's
    plane and ``inset`` inside its polygon's edges.
    """
    cons = []
    for m, (pl, f) in enumerate(facets):
        n, d = pl[:3], pl[3]
        cons.append({"type": "eq", "fun": lambda x, m=m, n=n, d=d: _facet_point(x, m) @ n - d})
        edges = []
        for a, b in zip(f, np.roll(f, -1, axis=0)):
            en = np.cross(b - a, n)
            if np.linalg.norm(en) == 0:
                continue
            en /= np.linalg.norm(en)
            if (cents[m] - a) @ en > 0:
                en = -en
            edges.append((en, en @ a - inset))
        E = np.array([e for e, _ in edges])
        ed = np.array([v for _, v in edges])
        cons.append({"type": "ineq", "fun": lambda x, m=m, E=E, ed=ed: ed - E @ _facet_point(x, m)})
    return cons


def _facet_point(x: np.ndarray, m: int) -> np.ndarray:
    """The NLP's point on facet m: parameter ``x[6 + m]`` along the segment x[:3] -> x[3:6]."""
    return x[:3] + x[6 + m] * (x[3:6] - x[:3])


def _inset_bounds(lo, hi, inset: float) -> list[tuple[float, float]]:
    """Per axis [lo + inset, hi - inset] (the box itself where it is thinner than 2 insets)."""
    return [
        (lo[i] + inset, hi[i] - inset) if hi[i] - lo[i] > 2 * inset else (lo[i], hi[i])
        for i in range(3)
    ]


def label_paper(
    ctx: Context, a: Box, b: Box, *, seed: int = 0, budget: int = 64
) -> Label:
    """Label the pair with Algorithm 1 (module docstring)."""
    world = ctx.world
    tests = 1
    if world.hull_free(a, b):
        return Label(status=Status.FULL, proof="hull", tests=tests)
    alo, ahi = lift_box(a)
    blo, bhi = lift_box(b)
    dec = Decomposition(ctx, alo=alo, ahi=ahi, blo=blo, bhi=bhi)
    tests += 1
    if not dec.connected():
        return Label(status=Status.OCCLUDED, proof="bsp-graph", tests=tests)
    paths, finished, lps = _search(dec, max_lp=4 * max(int(budget), 1))
    tests += lps
    if finished and not paths:
        return Label(status=Status.OCCLUDED, proof="lp", tests=tests)
    rng = np.random.default_rng(pair_seed(a, b, seed))
    d = a.dims
    for path in paths[:4]:
        tests += 1
        cand = _nlp(dec, path, alo=alo, ahi=ahi, blo=blo, bhi=bhi)
        if cand is None:
            continue
        p, q = cand[0][:d], cand[1][:d]
        tests += 1
        if not witness.verify_free_segment(world, a, b, seg=(p, q), tol=1e-9):
            continue
        blocked, t = witness.find_blocked(ctx, a, b, rng=rng)
        tests += t
        if blocked is None:
            break
        free = (tuple(float(v) for v in p), tuple(float(v) for v in q))
        return Label(
            status=Status.PARTIAL,
            proof="nlp",
            free_segment=free,
            blocked_segment=blocked,
            tests=tests,
        )
    return Label(status=Status.UNKNOWN, proof="none", tests=tests)
