"""Solidity certificates from the raw triangles, for the independent re-proofs of ``check``.

"K lies in obstacle S" is certified without trusting any convex decomposition: K (convex,
closed) meets no triangle of S, and one point of K is in S by S's own membership predicate
(the one ``World.contains`` uses: the planes of a box or turbine part, the terrain height, the
mesh winding number). Proof: S's boundary lies in the union of S's triangles (the outer faces
of boxes and turbine parts, the terrain's top, skirts and bottom, the mesh itself), so K, being
connected and disjoint from them, lies wholly inside S or wholly outside it.

The triangle tests are separating-axis tests that answer "disjoint" only with a gap above
round-off (``planner.visibility.geom``), so every certificate is conservative.
"""

from __future__ import annotations

import numpy as np

from planner.visibility.geom import (
    EPS,
    box_planes,
    corners3,
    tris_maybe_meet_box,
    tris_maybe_meet_hull,
)
from planner.visibility.mesh_pieces import (
    MAX_PAIRS,
    WINDING_SLACK,
    closed_chain,
    face_planes,
    inside_planes,
    shells,
)
from planner.world.exact import MESH_INSIDE
from planner.world.segments import PlaneSet, points_in_cells, winding_numbers

ROUND = 1e-12  # relative round-off slack of a plane-side test


class Solids:
    """Per-world raw geometry: every solid's triangles with bounds, the exact pieces of the
    primitive obstacles (their definition: ``World.segment_blocked`` clips against them), and
    candidate convex blockers from the mesh shells (to be certified before use).
    """

    def __init__(self, world) -> None:
        self.world = world
        self.heightfields = list(world.heightfields)
        self._hf = {hf.solid: hf for hf in self.heightfields}
        verts = np.asarray(world.vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(world.faces, dtype=np.int64).reshape(-1, 3)
        self.tris = verts[faces]
        self.lo = self.tris.min(axis=1) if len(faces) else np.zeros((0, 3))
        self.hi = self.tris.max(axis=1) if len(faces) else np.zeros((0, 3))
        self.face_solid = np.asarray(world.face_solid, dtype=np.int64)
        self.solid_lo = np.array([s.lo for s in world.solids]).reshape(-1, 3)
        self.solid_hi = np.array([s.hi for s in world.solids]).reshape(-1, 3)
        self.exact = PlaneSet.of_pieces(world.pieces)
        first = {int(i): int(np.argmax(self.face_solid == i)) for i in np.unique(self.face_solid)}
        self.shells = [  # (planes, lo, hi, centroid, world face indices)
            (*sh[:4], sh[4] + first[s.index])
            for s in world.solids
            if not s.exact_pieces and len(s.faces)
            for sh in _shells(s)
        ]
        self.surfaces = [s.index for s in world.solids if s.surface]
        self._certified: dict[int, bool] = {}
        self._pieces: dict[int, np.ndarray] = {}

    # -- membership and isolation ---------------------------------------------------------
    def member(self, i: int, pts: np.ndarray) -> np.ndarray:
        """(n,) bool: the points lie in solid i, by the predicate ``World.contains`` uses;
        always False for an open mesh (only points on its triangles are in it, and a
        certificate needs a set that meets no triangle).
        """
        s = self.world.solids[i]
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        if s.surface:  # an open mesh has no inside: no convex set off its triangles is in it
            return np.zeros(len(pts), dtype=bool)
        if i in self._hf:
            return self._hf[i].contains(pts)
        if s.exact_pieces:
            if i not in self._pieces:
                self._pieces[i] = PlaneSet.of_pieces(s.pieces).planes
            return np.asarray(points_in_cells(pts, self._pieces[i]).any(axis=1), dtype=bool)
        return np.asarray(np.abs(winding_numbers(pts, s.vertices, s.faces)) > MESH_INSIDE)

    def faces_near(self, i: int | None, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Indices of the triangles (of solid i, or of every solid) whose bounds meet [lo, hi]."""
        m = np.all((self.lo <= hi) & (self.hi >= lo), axis=1)
        if i is not None:
            m &= self.face_solid == i
        return np.flatnonzero(m)

    def solids_at(self, p: np.ndarray) -> list[int]:
        """Solids whose point p lies in: the candidates for a certificate through p."""
        near = np.flatnonzero(np.all((self.solid_lo <= p) & (self.solid_hi >= p), axis=1))
        return [int(i) for i in near if self.member(int(i), p)[0]]

    def box_in_solid(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        """The closed box [lo, hi] lies in one obstacle: inside one exact piece, or meeting none
        of the triangles of a solid that holds its centre.
        """
        ex = self.exact
        if len(ex):
            idx = np.flatnonzero(np.all((ex.lo <= lo) & (ex.hi >= hi), axis=1))
            if len(idx) and points_in_cells(corners3(lo, hi), ex.planes[idx]).all(axis=0).any():
                return True
        for hf in self.heightfields:
            if _under_surface(hf, lo, hi):
                return True
        for i in self.solids_at((lo + hi) / 2.0):
            f = self.faces_near(i, lo, hi)
            if not tris_maybe_meet_box(self.tris[f], lo, hi).any():
                return True
        return False

    def flat_in_solid(
        self, pts: np.ndarray, planes: np.ndarray, dirs: np.ndarray, *, held: list[int]
    ) -> bool:
        """conv(pts) (a polygon or any convex point set; ``planes`` are halfspaces containing
        it, ``dirs`` include its edge directions) lies in one obstacle: meets no triangle of a
        solid that holds one of its points (``held``: ``solids_at`` of that point).
        """
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        gap = ROUND * (1.0 + float(np.abs(pts).max()))
        for i in held:
            f = self.faces_near(i, lo, hi)
            if not tris_maybe_meet_hull(self.tris[f], planes, pts, edge_dirs=dirs, gap=gap).any():
                return True
        return False

    def polytope_in_solid(
        self, planes: np.ndarray, lo, hi, *, c: np.ndarray, own: np.ndarray | None = None
    ) -> bool:
        """The polytope ``planes`` (bounded by [lo, hi], c strictly inside it) lies in one
        obstacle: some facet plane has all three vertices of every triangle of a solid holding c
        strictly beyond it (for the triangles ``own[j]``, plane j is tried).
        """
        if np.any(c @ planes[:, :3].T - planes[:, 3] >= 0):
            return False
        for i in self.solids_at(c):
            f = self.faces_near(i, lo, hi)
            rest = f if own is None else np.setdiff1d(f, own)
            if (own is None or self._beyond_own(planes, own)) and self._beyond(planes, rest):
                return True
        return False

    def _beyond(self, planes: np.ndarray, f: np.ndarray) -> bool:
        """Every triangle f has some plane with its three vertices strictly beyond it."""
        if len(f) * len(planes) > MAX_PAIRS:
            return False
        slack = ROUND * (1.0 + float(np.abs(planes[:, 3]).max()))
        step = max(1, 1_000_000 // max(len(planes), 1))
        for k in range(0, len(f), step):
            t = self.tris[f[k : k + step]]
            s = np.einsum("nvj,kj->nkv", t, planes[:, :3]) - planes[None, :, 3, None]
            if not np.all(np.any(np.all(s > slack, axis=2), axis=1)):
                return False
        return True

    def _beyond_own(self, planes: np.ndarray, own: np.ndarray) -> bool:
        """Triangle own[j] has its three vertices strictly beyond plane j."""
        slack = ROUND * (1.0 + float(np.abs(planes[:, 3]).max()))
        pl = planes[: len(own)]
        s = np.einsum("nvj,nj->nv", self.tris[own], pl[:, :3]) - pl[:, 3, None]
        return bool(np.all(s > slack))

    def column_in_solid(self, planes: np.ndarray) -> bool:
        """A terrain column (box planes from ``occluders.terrain_columns``) eroded by EPS lies in
        one obstacle.
        """
        lo = -planes[:3, 3] + EPS  # rows -x, -y, -z, +x, +y, +z (geom.box_planes)
        hi = planes[3:, 3] - EPS
        return bool(np.all(lo <= hi)) and self.box_in_solid(lo, hi)

    def shell_in_solid(self, k: int) -> bool:
        """Mesh shell candidate k (eroded by EPS) lies in its obstacle (cached)."""
        if k not in self._certified:
            planes, lo, hi, c, f = self.shells[k]
            pl = planes.copy()
            pl[:, 3] -= EPS
            self._certified[k] = self.polytope_in_solid(pl, lo, hi, c=c, own=f)
        return self._certified[k]

    def crossed(self, k: int, boxes) -> bool:
        """Shell k (a closed chain of triangles) separates its polytope (eroded by EPS) from
        one of the boxes (lo, hi): both lie off the shell's triangles with different winding
        numbers w.r.t. the shell (constant on each, as each is connected), so every path from
        the box into the polytope crosses the shell's triangles.
        """
        planes, lo, hi, c, f = self.shells[k]
        if not closed_chain(self.world.faces[f]):
            return False
        pl = planes.copy()
        pl[:, 3] -= EPS
        if np.any(c @ pl[:, :3].T - pl[:, 3] >= 0) or not self._beyond_own(pl, f):
            return False
        t = self.tris[f]
        verts, faces = self.world.vertices, self.world.faces[f]
        w = winding_numbers(np.array([c] + [(a + b) / 2.0 for a, b in boxes]), verts, faces)
        if np.any(np.abs(w - np.round(w)) > WINDING_SLACK):
            return False
        for (blo, bhi), wb in zip(boxes, np.round(w[1:])):
            if wb != np.round(w[0]) and not tris_maybe_meet_box(t, blo, bhi).any():
                return True
        return False


def _shells(s) -> list[tuple]:
    """Convex candidates of a mesh solid: per shell whose vertices lie inside all of its face
    planes, those planes (plane j from face j) plus its bounding box (so the candidate is
    bounded), its bounds, its vertex centroid and its faces (world indices, added by the
    caller). Orientation and closure are not assumed: certification decides.
    """
    verts = np.asarray(s.vertices, dtype=np.float64)
    faces = np.asarray(s.faces, dtype=np.int64)
    tol = 1e-9 * (1.0 + float(np.abs(verts).max(initial=0.0)))
    out = []
    for idx in shells(faces):
        f = faces[idx]
        pl = face_planes(verts, f, 1e-12)
        if pl is None:
            continue
        v = verts[np.unique(f)]
        if not inside_planes(v, pl, tol):
            continue
        lo, hi = v.min(axis=0), v.max(axis=0)
        pl = np.concatenate([pl, box_planes(lo, hi)])
        out.append((pl, lo, hi, v.mean(axis=0), idx))
    return out


def _under_surface(hf, lo: np.ndarray, hi: np.ndarray) -> bool:
    """The box lies in the terrain solid by its definition (zbot <= z <= surface height over the
    closed footprint): over each grid square the surface is a convex combination of the
    square's vertex heights, so it is at least their minimum.
    """
    fp = hf.footprint
    if np.any(lo[:2] < fp.lo_arr) or np.any(hi[:2] > fp.hi_arr) or lo[2] < hf.zbot:
        return False
    sl = hf.cells_overlapping(lo, hi)
    if sl is None:
        return False
    rows, cols = sl
    return bool(hi[2] <= hf.heights[rows.start : rows.stop + 1, cols.start : cols.stop + 1].min())
