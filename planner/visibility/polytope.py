"""Convex polyhedra as face lists, split by planes: the BSP cells of the paper method.

A :class:`Poly` is exactly the intersection of its halfspaces ``planes`` (rows n·x <= d);
the face polygons are float64 approximations used to classify cells against planes, to find
shared facets and to seed the nonlinear program. Classification uses a tolerance ``tol``:
a cell whose vertices are all within ``tol`` of one side is kept whole on that side.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(slots=True)
class Poly:
    """A convex polyhedron.

    Attributes:
        planes: (k, 4) rows (n, d), the polyhedron is {x : n·x <= d}.
        faces: list of (plane row, (m, 3) polygon vertices in order).
    """

    planes: np.ndarray
    faces: list[tuple[int, np.ndarray]]
    _verts: np.ndarray | None = None

    @property
    def vertices(self) -> np.ndarray:
        """(m, 3) the face polygons' vertices (repeated where faces meet), cached."""
        if self._verts is None:
            self._verts = (
                np.concatenate([f for _, f in self.faces]) if self.faces else np.zeros((0, 3))
            )
        return self._verts

    @classmethod
    def box(cls, lo: np.ndarray, hi: np.ndarray) -> Poly:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        planes, faces = [], []
        for ax in range(3):
            u, w = [k for k in range(3) if k != ax]
            for side, val in ((-1.0, lo[ax]), (1.0, hi[ax])):
                n = np.zeros(3)
                n[ax] = side
                planes.append([*n, side * val])
                quad = []
                for cu, cw in ((0, 0), (1, 0), (1, 1), (0, 1)):
                    x = np.empty(3)
                    x[ax] = val
                    x[u] = (lo[u], hi[u])[cu]
                    x[w] = (lo[w], hi[w])[cw]
                    quad.append(x)
                faces.append((len(planes) - 1, np.array(quad)))
        return cls(planes=np.array(planes), faces=faces)


def _order_cap(pts: np.ndarray, n: np.ndarray) -> np.ndarray | None:
    pts = np.unique(np.round(pts, 12), axis=0)
    if len(pts) < 3:
        return None
    c = pts.mean(axis=0)
    e1 = pts[np.argmax(np.linalg.norm(pts - c, axis=1))] - c
    if np.linalg.norm(e1) == 0:
        return None
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    ang = np.arctan2((pts - c) @ e2, (pts - c) @ e1)
    poly = pts[np.argsort(ang)]
    area = polygon_area(poly)
    return poly if area > 1e-14 else None


def polygon_area(poly: np.ndarray) -> float:
    """Area of a planar polygon (m, 3) with ordered vertices."""
    r = poly[1:] - poly[0]
    return float(np.linalg.norm(np.cross(r[:-1], r[1:]).sum(axis=0)) / 2.0)


def _clip(p: Poly, n: np.ndarray, d: float, *, tol: float) -> Poly | None:
    """P ∩ {n·x <= d} (callers have checked that the plane cuts p)."""
    faces: list[tuple[int, np.ndarray]] = []
    cap: list[np.ndarray] = []
    for row, v in p.faces:
        s = v @ n - d
        if np.all(s <= tol):
            faces.append((row, v))
            cap.extend(v[np.abs(s) <= tol])
            continue
        if np.all(s >= -tol):
            cap.extend(v[np.abs(s) <= tol])
            continue
        out = []
        m = len(v)
        for i in range(m):
            a, b = v[i], v[(i + 1) % m]
            sa, sb = s[i], s[(i + 1) % m]
            if sa <= tol:
                out.append(a)
                if abs(sa) <= tol:
                    cap.append(a)
            if (sa < -tol and sb > tol) or (sa > tol and sb < -tol):
                x = a + (sa / (sa - sb)) * (b - a)
                out.append(x)
                cap.append(x)
        if len(out) >= 3:
            faces.append((row, np.array(out)))
    planes = np.concatenate([p.planes, [[*n, d]]])
    if cap:
        poly = _order_cap(np.array(cap), n)
        if poly is not None:
            faces.append((len(planes) - 1, poly))
    if len(faces) < 4:
        return None
    return Poly(planes=planes, faces=faces)


def split(p: Poly, plane: np.ndarray, tol: float) -> tuple[Poly | None, Poly | None]:
    """(p ∩ {n·x <= d}, p ∩ {n·x >= d}); a side is None when empty (up to ``tol``), and p is
    returned whole when all its vertices lie within ``tol`` of one side.
    """
    n, d = np.asarray(plane[:3], float), float(plane[3])
    s = p.vertices @ n - d
    if np.all(s <= tol):
        return p, None
    if np.all(s >= -tol):
        return None, p
    return _clip(p, n, d, tol=tol), _clip(p, -n, -d, tol=tol)


def separated(
    vi: np.ndarray, pi: np.ndarray, *, vj: np.ndarray, pj: np.ndarray, tol: float
) -> bool:
    """True if a facet plane of one polytope has all the other's vertices beyond ``tol``: the
    polytopes are disjoint. False means they may touch (conservative).
    """
    if len(vi) == 0 or len(vj) == 0:
        return True
    si = vj @ pi[:, :3].T - pi[:, 3]
    if np.any(np.all(si > tol, axis=0)):
        return True
    sj = vi @ pj[:, :3].T - pj[:, 3]
    return bool(np.any(np.all(sj > tol, axis=0)))


def clip_polygon(poly: np.ndarray, planes: np.ndarray, tol: float) -> np.ndarray | None:
    """A planar convex polygon (m, 3) clipped by halfspaces (k, 4); None if (nearly) empty."""
    v = poly
    for n0, n1, n2, d in planes:
        n = np.array([n0, n1, n2])
        s = v @ n - d
        if np.all(s <= tol):
            continue
        if np.all(s >= -tol):
            return None
        out = []
        for i in range(len(v)):
            a, b = v[i], v[(i + 1) % len(v)]
            sa, sb = s[i], s[(i + 1) % len(v)]
            if sa <= tol:
                out.append(a)
            if (sa < -tol and sb > tol) or (sa > tol and sb < -tol):
                out.append(a + (sa / (sa - sb)) * (b - a))
        if len(out) < 3:
            return None
        v = np.array(out)
    return v
