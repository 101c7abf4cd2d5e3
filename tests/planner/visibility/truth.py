"""Ground truth for mesh worlds, independent of the World: a segment is blocked iff it meets a
(closed) triangle or starts inside the solid (w != 0); w by signed ray crossings. Float
orientation tests decide where their sign is certain; the rest is redone exactly in
rationals (``fractions.Fraction`` of the float coordinates), so every answer is exact.
"""

from __future__ import annotations

from fractions import Fraction

import numpy as np

REL = 1e-9  # a float orientation this small (relative to its terms) is recomputed exactly


def _orient(a, b, c, d):
    """(...) float det[b - a, c - a, d - a] and an upper bound of its terms' magnitude."""
    u, v, w = b - a, c - a, d - a
    det = np.einsum("...i,...i->...", u, np.cross(v, w))
    mag = np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1) * np.linalg.norm(w, axis=-1)
    return det, mag


def _sign(det, mag):
    """+1 / -1 where certain, 0 where the exact value must decide."""
    s = np.sign(det)
    s[np.abs(det) <= REL * (mag + 1e-300)] = 0
    return s


def _q(x) -> tuple[Fraction, ...]:
    return tuple(Fraction(float(t)) for t in x)


def _qorient(a, b, c, d) -> int:
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    w = [d[i] - a[i] for i in range(3)]
    det = (
        u[0] * (v[1] * w[2] - v[2] * w[1])
        - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0])
    )
    return (det > 0) - (det < 0)


def _qorient2(a, b, c) -> int:
    det = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (det > 0) - (det < 0)


def _qseg_tri(p, q, a, b, c) -> bool:
    """Exact: the closed segment pq meets the closed triangle abc (non-degenerate)."""
    o1, o2 = _qorient(a, b, c, p), _qorient(a, b, c, q)
    if o1 * o2 > 0:
        return False
    if o1 == 0 and o2 == 0:  # coplanar: 2D test in the projection dropping the normal's axis
        n = [
            (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1]),
            (b[2] - a[2]) * (c[0] - a[0]) - (b[0] - a[0]) * (c[2] - a[2]),
            (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]),
        ]
        k = max(range(3), key=lambda i: abs(n[i]))
        keep = [i for i in range(3) if i != k]
        P, Q, A, Bq, C = ([x[i] for i in keep] for x in (p, q, a, b, c))
        tri = [A, Bq, C]
        if _qorient2(A, Bq, C) < 0:
            tri = [A, C, Bq]

        def inside(x):
            return all(_qorient2(tri[i], tri[(i + 1) % 3], x) >= 0 for i in range(3))

        if inside(P) or inside(Q):
            return True
        for i in range(3):
            e0, e1 = tri[i], tri[(i + 1) % 3]
            d1, d2 = _qorient2(P, Q, e0), _qorient2(P, Q, e1)
            d3, d4 = _qorient2(e0, e1, P), _qorient2(e0, e1, Q)
            if d1 * d2 <= 0 and d3 * d4 <= 0 and (d1, d2, d3, d4) != (0, 0, 0, 0):
                return True
            if (d1, d2, d3, d4) == (0, 0, 0, 0):  # collinear: overlap of the projections
                j = 0 if P[0] != Q[0] or e0[0] != e1[0] else 1
                lo, hi = sorted((P[j], Q[j]))
                if max(lo, min(e0[j], e1[j])) <= min(hi, max(e0[j], e1[j])):
                    return True
        return False
    s = [_qorient(p, q, a, b), _qorient(p, q, b, c), _qorient(p, q, c, a)]
    return all(x >= 0 for x in s) or all(x <= 0 for x in s)


def segments_hit(p: np.ndarray, q: np.ndarray, tris: np.ndarray) -> np.ndarray:
    """(s,) bool, exact: segment p[i]→q[i] meets some triangle of the (m, 3, 3) array."""
    P, Q = p[:, None, :], q[:, None, :]
    A, Bv, C = tris[None, :, 0], tris[None, :, 1], tris[None, :, 2]
    s1, s2 = _sign(*_orient(A, Bv, C, P)), _sign(*_orient(A, Bv, C, Q))
    e = np.stack(
        [_sign(*_orient(P, Q, A, Bv)), _sign(*_orient(P, Q, Bv, C)), _sign(*_orient(P, Q, C, A))]
    )
    miss = (s1 * s2 > 0) | ((s1 * s2 < 0) & (np.any(e > 0, axis=0) & np.any(e < 0, axis=0)))
    hit = (s1 * s2 < 0) & (np.all(e > 0, axis=0) | np.all(e < 0, axis=0))
    out = hit.any(axis=1)
    for i, j in zip(*np.nonzero(~miss & ~hit & ~out[:, None])):
        if not out[i] and _qseg_tri(_q(p[i]), _q(q[i]), *(_q(t) for t in tris[j])):
            out[i] = True
    return out


def winding(x: np.ndarray, tris: np.ndarray, rng: np.random.Generator) -> int:
    """Exact winding number of the closed triangle chain at a point on none of its triangles:
    signed crossings of a segment from x to a far point, redrawn while it is degenerate
    (through an edge, a vertex or in a face plane: exact zero orientations).
    """
    span = float(np.abs(tris).max()) * 4 + 10.0
    X = _q(x)
    for _ in range(50):
        d = rng.normal(size=3)
        far = x + span * d / np.linalg.norm(d)
        F = _q(far)
        w, ok = 0, True
        s1, s2 = _sign(*_orient(tris[:, 0], tris[:, 1], tris[:, 2], x[None])), _sign(
            *_orient(tris[:, 0], tris[:, 1], tris[:, 2], far[None])
        )
        for j in np.flatnonzero(s1 * s2 <= 0):
            a, b, c = (_q(t) for t in tris[j])
            o1, o2 = _qorient(a, b, c, X), _qorient(a, b, c, F)
            if o1 * o2 > 0:
                continue
            if o1 == 0 and o2 == 0:
                ok = False  # the segment lies in the triangle's plane: redraw
                break
            if o1 == 0 or o2 == 0:
                continue  # meets the plane only at x or at far, both off the triangle
            e = [_qorient(X, F, a, b), _qorient(X, F, b, c), _qorient(X, F, c, a)]
            if 0 in e and (all(v >= 0 for v in e) or all(v <= 0 for v in e)):
                ok = False  # through an edge or a vertex
                break
            if all(v > 0 for v in e) or all(v < 0 for v in e):
                w += 1 if o1 < 0 else -1  # leaving through the face's outward side
        if ok:
            return w
    raise RuntimeError("no generic ray found")


class Truth:
    """Exact blocked/free answers for segments in a mesh-only world (triangles and winding)."""

    def __init__(self, tris: np.ndarray, seed: int = 0) -> None:
        self.tris = np.asarray(tris, dtype=np.float64)
        self.rng = np.random.default_rng(seed)

    def inside(self, x: np.ndarray) -> bool:
        """x is in the solid: on a triangle (a zero-length segment) or w != 0."""
        if segments_hit(x[None], x[None], self.tris)[0]:
            return True
        return winding(x, self.tris, self.rng) != 0

    def blocked(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(s,) bool: each segment meets the solid (a triangle, or it starts inside)."""
        hit = segments_hit(p, q, self.tris)
        todo = np.flatnonzero(~hit)
        while len(todo):  # w is constant along a segment that meets no triangle: reuse it
            ref = todo[0]
            hit[ref] = winding(p[ref], self.tris, self.rng) != 0
            rest = todo[1:]
            same = ~segments_hit(p[rest], np.repeat(p[ref][None], len(rest), 0), self.tris)
            hit[rest[same]] = hit[ref]
            todo = rest[~same]
        return hit
