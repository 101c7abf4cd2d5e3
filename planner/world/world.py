"""Obstacles as geometry, built once per scene: collision, containment, exact segments, rays.

Every method takes points and boxes in scene dimensions (2 or 3) and lifts 2D input
(``planner.core.geometry``). Obstacles are closed sets: touching counts as meeting.

Exactness: segment tests clip in float64 against the exact convex pieces (boxes, terrain
prisms, turbine parts) and against every triangle of the other solids (meshes), each as a
zero-thickness slab; ``verify_free`` / ``verify_blocked`` repeat this with the cells grown /
shrunk by the margin, so they never contradict ``segment_blocked``. Hull and box collision
use python-fcl (GJK, ``GST_LIBCCD``) on the solids' triangles with the query grown by
``World.delta``, plus a containment check (a query touching no triangle may lie in a solid).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence

import fcl
import numpy as np
from scipy.spatial import ConvexHull

from planner.core.geometry import Box, ConvexPiece, Solid, lift_points
from planner.core.model import Scene
from planner.core.pieces import PieceChain
from planner.world.exact import MESH_INSIDE, ExactSegments
from planner.world.inside import box_inside
from planner.world.raycast import RayCaster
from planner.world.segments import (
    PlaneSet,
    points_in_cells,
    segment_hits,
    triangle_slabs,
    winding_numbers,
)
from planner.world.shapes import build_solids
from planner.world.surface import points_on_triangles
from planner.world.terrain import Heightfield, build_heightfields
from planner.world.terrain_fcl import TerrainFCL, bvh_object

_CORNER_SIGNS = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool)
SEGMENT_CHUNK = 512  # segments per batch of segments_blocked_exact


class Occupancy(enum.Enum):
    """How a box relates to the obstacles (see :meth:`World.box_occupancy`)."""

    FREE = "free"
    BLOCKED = "blocked"
    MIXED = "mixed"


class World:
    """Geometry queries over a scene's obstacles.

    Attributes:
        scene, dimensions: the scene and its dimension (2 or 3).
        solids: one Solid per obstacle (3D).
        pieces: every convex piece of the exact solids (``piece.solid`` = solid index).
        vertices, faces, face_solid: all triangles merged: (n, 3) float64, (m, 3) int64, (m,)
            int64 solid index per face.
        heightfields: the Heightfield of every heightmap obstacle.
        surface_slabs: the triangles of the open meshes (surfaces) as 5-plane slabs
            (:func:`~planner.world.segments.triangle_slabs`).
        bounds: the world bounds in 3D (2D bounds lifted like a cell).
        delta: growth (m) applied to FCL queries so that touching reads as contact.
        derived: per-world data of later stages, keyed by their module (built on first use).
    """

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.dimensions = scene.dimensions
        self.solids: tuple[Solid, ...] = build_solids(scene)
        self.heightfields: list[Heightfield] = list(build_heightfields(scene).values())
        self.bounds: Box = scene.bounds.lifted()
        diag = float(np.linalg.norm(self.bounds.size))
        self.delta = 1e-6 * max(diag, 10.0)
        self.pieces: Sequence[ConvexPiece] = PieceChain(
            [s.pieces for s in self.solids if s.exact_pieces]
        )
        offs = np.cumsum([0] + [len(s.vertices) for s in self.solids])
        if self.solids:
            self.vertices = np.concatenate([s.vertices for s in self.solids]).astype(np.float64)
            self.faces = np.concatenate([s.faces + o for s, o in zip(self.solids, offs)]).astype(
                np.int64
            )
            self.face_solid = np.concatenate(
                [np.full(len(s.faces), s.index, dtype=np.int64) for s in self.solids]
            )
        else:
            self.vertices = np.zeros((0, 3))
            self.faces = np.zeros((0, 3), dtype=np.int64)
            self.face_solid = np.zeros(0, dtype=np.int64)
        self._solid_lo = np.array([s.lo for s in self.solids]).reshape(-1, 3)
        self._solid_hi = np.array([s.hi for s in self.solids]).reshape(-1, 3)
        # exact non-terrain pieces (containment, box inside); the segment engine adds the
        # terrain prisms and the mesh triangles (planner.world.exact)
        self._solid_cells = PlaneSet.of_pieces(
            PieceChain([s.pieces for s in self.solids if s.exact_pieces and s.kind != "heightmap"])
        )
        # voxel prefilter of _solid_cells, built on first bulk contains()
        self._mask: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._exact = ExactSegments(self.solids, self.heightfields, self._solid_cells)
        self._meshes = self._exact.meshes
        surf = {s.index for s in self._exact.surfaces}
        on = np.isin(self._exact.slabs.solid, list(surf))
        self.surface_slabs = PlaneSet(
            planes=self._exact.slabs.planes[on],
            lo=self._exact.slabs.lo[on],
            hi=self._exact.slabs.hi[on],
            solid=self._exact.slabs.solid[on],
        )
        hfs = {hf.solid: hf for hf in self.heightfields}
        self._fcl = [  # terrain: tiles built on first use (planner.world.terrain_fcl)
            TerrainFCL(s, hfs[s.index]) if s.index in hfs else bvh_object(s.vertices, s.faces)
            for s in self.solids
        ]
        self._request = fcl.CollisionRequest(
            num_max_contacts=1, enable_contact=False, gjk_solver_type=fcl.GJKSolverType.GST_LIBCCD
        )
        self._caster = RayCaster(self.vertices, self.faces)
        self._mesh_casters = [RayCaster(s.vertices, s.faces) for s in self._meshes]
        # precomputations of later stages, built on first use and kept with this world (e.g.
        # planner.visibility.context); a pickled World starts with none
        self.derived: dict[str, object] = {}

    def __reduce__(self):
        """Pickle as the scene only (FCL and embree objects are rebuilt): process pools can
        ship a World to workers.
        """
        return (World, (self.scene,))

    # ------------------------------------------------------------------ building blocks

    def _lift(self, points) -> np.ndarray:
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape[-1] != self.dimensions and not (self.dimensions == 2 and pts.shape[-1] == 3):
            raise ValueError(f"expected points with {self.dimensions} coordinates, got {pts.shape}")
        return lift_points(pts)

    def _lift_box(self, box: Box) -> Box:
        if box.dims not in (self.dimensions, 3):
            raise ValueError(f"expected a {self.dimensions}D box, got {box}")
        return box.lifted()

    def _near_solids(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        m = np.all(self._solid_lo <= hi, axis=1) & np.all(self._solid_hi >= lo, axis=1)
        return np.flatnonzero(m)

    def _touches(self, geom: fcl.CollisionGeometry, tf: fcl.Transform, *, lo, hi) -> bool:
        """Whether the FCL geometry (placed by tf, bounds [lo, hi]) meets any solid's triangles."""
        near = self._near_solids(lo, hi)
        if len(near) == 0:
            return False
        obj = fcl.CollisionObject(geom, tf)
        for k in near:
            target = self._fcl[k]
            if isinstance(target, TerrainFCL):
                if target.touches(obj, self._request, lo=lo, hi=hi):
                    return True
                continue
            res = fcl.CollisionResult()
            fcl.collide(obj, target, self._request, res)
            if res.is_collision:
                return True
        return False

    # ------------------------------------------------------------------ containment

    def contains(self, points, *, fast_meshes: bool = False) -> np.ndarray:
        """(n,) bool: each point lies in (the closure of) some obstacle.

        Exact for convex pieces (planes) and terrain (surface height); closed meshes by the
        generalized winding number (points on a face or an edge count as inside), or with
        ``fast_meshes`` by a float32 embree guess (first triangle hit along +z faces away from
        the point); open meshes (surfaces) only on a triangle (float64; skipped by
        ``fast_meshes``, which is a guess: a point off a surface's triangles is not in it).
        """
        pts = self._lift(points).reshape(-1, 3)
        out = np.zeros(len(pts), dtype=bool)
        if len(pts) == 0:
            return out
        cells = self._solid_cells
        if len(cells):
            if len(pts) <= 16:
                lo, hi = pts.min(axis=0), pts.max(axis=0)
                idx = cells.near(lo, hi)
                if len(idx):
                    out |= points_in_cells(pts, cells.planes[idx]).any(axis=1)
            elif len(pts) * len(cells) * cells.planes.shape[1] <= 1_000_000:
                out |= points_in_cells(pts, cells.planes).any(axis=1)
            else:
                out |= self._contains_cells(pts, cells)
        for hf in self.heightfields:
            out |= hf.contains(pts)
        for s, caster in zip(self._meshes, self._mesh_casters):
            m = ~out & np.all(pts >= s.lo, axis=1) & np.all(pts <= s.hi, axis=1)
            if not m.any():
                continue
            rows = np.flatnonzero(m)
            if fast_meshes:
                up = np.tile([0.0, 0.0, 1.0], (len(rows), 1))
                out[rows[caster.inside(pts[rows], up)]] = True
            else:
                w = winding_numbers(pts[rows], s.vertices, s.faces)
                out[rows[np.abs(w) > MESH_INSIDE]] = True
        if len(self.surface_slabs) and not fast_meshes and not out.all():
            rest = np.flatnonzero(~out)
            out[rest] = points_on_triangles(pts[rest], self.surface_slabs)
        return out

    @staticmethod
    def _voxel_mask(
        cells: PlaneSet, res: int = 64
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(origin, step, mask): a res^3 grid over the cells' bounds marking every voxel that a
        cell's bounding box meets (a point in an unmarked voxel is in no cell).
        """
        glo, ghi = cells.lo.min(axis=0), cells.hi.max(axis=0)
        step = np.maximum(ghi - glo, 1e-9) / res
        mask = np.zeros((res, res, res), dtype=bool)
        i0 = np.clip(np.floor((cells.lo - glo) / step).astype(np.int64), 0, res - 1)
        i1 = np.clip(np.floor((cells.hi - glo) / step).astype(np.int64), 0, res - 1)
        for a, b in zip(i0, i1):
            mask[a[0] : b[0] + 1, a[1] : b[1] + 1, a[2] : b[2] + 1] = True
        return glo, ghi, step, mask

    def _contains_cells(self, pts: np.ndarray, cells: PlaneSet) -> np.ndarray:
        """Many points against many cells: voxel prefilter, sort by x, then per cell test only
        the points in its x-slab.
        """
        out = np.zeros(len(pts), dtype=bool)
        if self._mask is None:
            self._mask = self._voxel_mask(cells)
        glo, ghi, step, mask = self._mask
        inb = np.flatnonzero(np.all(pts >= glo, axis=1) & np.all(pts <= ghi, axis=1))
        if len(inb):
            v = np.clip(np.floor((pts[inb] - glo) / step).astype(np.int64), 0, mask.shape[0] - 1)
            inb = inb[mask[v[:, 0], v[:, 1], v[:, 2]]]
        if len(inb) == 0:
            return out
        order = inb[np.argsort(pts[inb, 0])]
        xs, ys, zs = pts[order, 0], pts[order, 1], pts[order, 2]
        i0 = np.searchsorted(xs, cells.lo[:, 0], side="left")
        i1 = np.searchsorted(xs, cells.hi[:, 0], side="right")
        for j in np.flatnonzero(i1 > i0):
            a, b = i0[j], i1[j]
            lo, hi = cells.lo[j], cells.hi[j]
            y, z = ys[a:b], zs[a:b]
            m = (y >= lo[1]) & (y <= hi[1]) & (z >= lo[2]) & (z <= hi[2])
            if m.any():
                sel = order[a:b][m]
                sel = sel[~out[sel]]
                out[sel] = points_in_cells(pts[sel], cells.planes[j : j + 1])[:, 0]
        return out

    # ------------------------------------------------------------------ boxes and hulls

    def box_occupancy(self, box: Box, *, radius: float = 0.0) -> Occupancy:
        """FREE: the box grown by ``radius`` misses every obstacle (touching is not free);
        BLOCKED: the box itself lies inside obstacles; else MIXED. Sound both ways.
        """
        if not radius >= 0:
            raise ValueError(f"radius must be >= 0, got {radius}")
        b = self._lift_box(box)
        grown = b.grown(radius + self.delta)
        if not self._box_touches(grown):
            return Occupancy.BLOCKED if self.contains(b.center[None])[0] else Occupancy.FREE
        if self.box_inside(b):
            return Occupancy.BLOCKED
        if (
            radius > 0
            and not self._box_touches(b.grown(self.delta))
            and self.contains(b.center[None])[0]
        ):
            return Occupancy.BLOCKED
        return Occupancy.MIXED

    def _box_touches(self, g: Box) -> bool:
        size = g.size
        return self._touches(fcl.Box(*size), fcl.Transform(g.center), lo=g.lo_arr, hi=g.hi_arr)

    def box_inside(self, box: Box) -> bool:
        """True only if the box lies inside the obstacles (``planner.world.inside``; no FCL)."""
        b = self._lift_box(box)
        return box_inside(self._solid_cells, self.heightfields, lo=b.lo_arr, hi=b.hi_arr)

    def hull_points(self, a: Box, b: Box) -> np.ndarray:
        """(16, 3) corners of a and b (lifted) grown by ``delta``: their hull is the FULL test's
        query, always full-dimensional.
        """
        out = np.empty((16, 3))
        for k, bx in enumerate((self._lift_box(a), self._lift_box(b))):
            lo = np.asarray(bx.lo) - self.delta
            hi = np.asarray(bx.hi) + self.delta
            out[8 * k : 8 * k + 8] = np.where(_CORNER_SIGNS, hi, lo)
        return out

    def hull_free(self, a: Box, b: Box) -> bool:
        """FULL test: conv(a ∪ b) grown by ``delta`` misses every obstacle, including the case of
        a hull wholly inside a solid. True only if proven (up to FCL's GJK).
        """
        pts = self.hull_points(a, b)
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        if len(self._near_solids(lo, hi)) == 0:
            return True
        if self.contains(pts[:1])[0]:
            return False
        hull = ConvexHull(pts, qhull_options="QJ Pp")  # joggled: always simplicial, fast
        # faces index the 16 points (non-hull points are interior: they never change GJK's
        # support function); every index is valid, so FCL cannot read out of bounds
        flat = np.empty((len(hull.simplices), 4), dtype=np.int64)
        flat[:, 0] = 3
        flat[:, 1:] = hull.simplices
        geom = fcl.Convex(pts, len(flat), flat.ravel().tolist())
        return not self._touches(geom, fcl.Transform(), lo=lo, hi=hi)

    # ------------------------------------------------------------------ exact segments

    def solid_at_segment(self, p, q) -> int | None:
        """Index of the obstacle the closed segment p->q meets first, or None (float64)."""
        p3, q3 = self._lift(p).reshape(3), self._lift(q).reshape(3)
        hit = self._exact.first_hit(p3, q3, 0.0)
        return None if hit is None else hit[1]

    def segment_blocked(self, p, q) -> bool:
        """Exact float64 reference: the closed segment p->q meets an obstacle (including a
        segment wholly inside a solid).
        """
        return self.solid_at_segment(p, q) is not None

    def segments_blocked_exact(self, P, Q) -> np.ndarray:
        """(n,) bool: ``segment_blocked`` for each row, batched (exact float64).

        Every segment is clipped (:func:`~planner.world.segments.segment_hits`) against the
        cells whose bounds meet its own, all pairs at once (:mod:`planner.world.exact`); in
        worlds of many triangles a segment is first clipped against the one triangle embree
        reports it hits first, and is blocked if that exact clip confirms it.

        Args:
            P, Q: (n, dims) segment endpoints in scene dimensions.
        """
        P3, Q3 = self._lift(P).reshape(-1, 3), self._lift(Q).reshape(-1, 3)
        out = self._confirmed_hits(P3, Q3)
        rest = np.flatnonzero(~out)
        for s in range(0, len(rest), SEGMENT_CHUNK):
            r = rest[s : s + SEGMENT_CHUNK]
            out[r] = self._exact.blocked(P3[r], Q3[r])
        return out

    def _confirmed_hits(self, P3: np.ndarray, Q3: np.ndarray) -> np.ndarray:
        """(n,) bool: the triangle embree reports first for a segment is met by it in exact
        float64 clipping (every triangle lies on its obstacle's closed boundary, so a confirmed
        row is blocked); False rows are undecided. Spares big meshes the all-pairs kernel.
        """
        out = np.zeros(len(P3), dtype=bool)
        if len(self.faces) < 4096 or len(P3) == 0:
            return out
        tri = self._caster.first_triangle(P3, Q3 - P3)
        rows = np.flatnonzero(tri >= 0)
        if len(rows) == 0:
            return out
        slabs = triangle_slabs(self.vertices, self.faces[tri[rows]], 0)
        if len(slabs) == len(rows):  # no degenerate triangle hit: rows and slabs align
            out[rows] = segment_hits(P3[rows], Q3[rows], slabs.planes)
        return out

    def verify_free(self, p, q, *, margin: float = 1e-6) -> bool:
        """Proof that every point of p->q is farther than ``margin`` from every obstacle."""
        _check_margin(margin)
        p3, q3 = self._lift(p).reshape(3), self._lift(q).reshape(3)
        return self._exact.first_hit(p3, q3, float(margin)) is None

    def verify_blocked(self, p, q, *, margin: float = 1e-6) -> bool:
        """Proof that p->q meets an obstacle's interior: a point of the segment whose
        ``margin``-ball lies inside one obstacle.
        """
        _check_margin(margin)
        p3, q3 = self._lift(p).reshape(3), self._lift(q).reshape(3)
        return self._exact.deep_point(p3, q3, float(margin))

    # ------------------------------------------------------------------ batched rays

    def segments_blocked(self, P, Q) -> np.ndarray:
        """(n,) bool guess (embree, float32): segment P[i]->Q[i] meets a triangle, or lies wholly
        inside a solid (float64 ``contains`` of the start of every missed segment). Near-grazing segments may read either way: confirm with
        ``verify_free`` / ``verify_blocked`` before relying on an answer.
        """
        P3, Q3 = self._lift(P).reshape(-1, 3), self._lift(Q).reshape(-1, 3)
        D = Q3 - P3
        hit = self._caster.occluded(P3, D)
        miss = np.flatnonzero(~hit)
        if len(miss):  # a segment that meets no triangle lies wholly inside or outside
            hit[miss] = self.contains(P3[miss], fast_meshes=True)
        return hit


def _check_margin(margin: float) -> None:
    if not margin >= 0:
        raise ValueError(f"margin must be >= 0, got {margin}")
