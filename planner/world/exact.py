"""The exact segment engine of a World: float64 clipping against every obstacle's cells.

Cells are the convex pieces of the exact solids, the terrain prisms (found per segment by a
grid walk, :func:`~planner.world.terrain.terrain_prisms`) and every triangle of the meshes as a
zero-thickness slab (:func:`~planner.world.segments.triangle_slabs`); a segment that meets no
cell is still blocked when it starts inside a closed mesh (generalized winding number). Open
meshes (surfaces, :mod:`planner.world.surface`) have triangles only: no winding number. Many segments
at once (:meth:`ExactSegments.blocked`) are clipped against the cells whose bounds meet their
own, all (segment, cell) pairs in one kernel call; a segment near very many cells (a long one
low over terrain) takes the grid walk alone. Points are 3D here; :class:`~planner.world.World`
lifts 2D input first.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from planner.core.geometry import Solid
from planner.world.segments import (
    PlaneSet,
    clip_segment,
    points_in_cells,
    segment_hits,
    triangle_slabs,
    winding_numbers,
)
from planner.world.surface import robust_crossing
from planner.world.terrain import Heightfield, terrain_prisms

MESH_INSIDE = 0.05  # |winding number| above this counts as inside a mesh (faces give 0.5)
PAIR_CHUNK = 16_384  # (segment, cell) pairs clipped at once: bounded memory
MAX_ROW_CELLS = 2048  # a segment near more cells walks the terrain grid alone


class ExactSegments:
    """Exact float64 segment tests against the cells of a world's solids.

    Args:
        solids: the world's solids (3D), in obstacle order.
        heightfields: the Heightfield of every heightmap solid.
        solid_cells: the convex pieces of the exact solids other than terrain.

    Attributes:
        solid_cells, slabs: the exact non-terrain pieces, and the mesh triangles as slabs.
        terrain: (heightfield, its prisms) per heightmap solid.
        cells: every exact cell (pieces and terrain prisms), for batched clipping.
        meshes: the closed solids without exact pieces (winding-number membership).
        surfaces: the open meshes (their triangles only).
    """

    def __init__(
        self, solids: tuple[Solid, ...], heightfields: list[Heightfield], solid_cells: PlaneSet
    ) -> None:
        by_index = {s.index: s for s in solids}
        self.heightfields = heightfields
        self.solid_cells = solid_cells
        self.terrain = [(hf, PlaneSet.of_pieces(by_index[hf.solid].pieces)) for hf in heightfields]
        self.cells = PlaneSet.concat([solid_cells] + [c for _, c in self.terrain])
        self.meshes = [s for s in solids if not s.exact_pieces and not s.surface]
        self.surfaces = [s for s in solids if s.surface]
        self.slabs = PlaneSet.concat(
            [triangle_slabs(s.vertices, s.faces, s.index) for s in solids if not s.exact_pieces]
        )

    def candidates(
        self, p: np.ndarray, q: np.ndarray, pad: float
    ) -> Iterator[tuple[PlaneSet, np.ndarray]]:
        """(cells, indices) to clip p->q against: every cell that may lie within ``pad``."""
        lo, hi = np.minimum(p, q), np.maximum(p, q)
        for cells in (self.solid_cells, self.slabs):
            if len(cells):
                yield cells, cells.near(lo, hi, pad)
        for hf, cells in self.terrain:
            yield cells, terrain_prisms(hf, p, q, pad=pad)

    def first_hit(self, p: np.ndarray, q: np.ndarray, offset: float) -> tuple[float, int] | None:
        """(t, solid) of the earliest contact of p->q with the cells grown by ``offset``."""
        best: tuple[float, int] | None = None
        for cells, idx in self.candidates(p, q, max(offset, 0.0)):
            if len(idx) == 0:
                continue
            hit, t0, _ = clip_segment(p, q, cells.planes[idx], offset=offset)
            if hit.any():
                j = int(np.argmin(np.where(hit, t0, np.inf)))
                if best is None or t0[j] < best[0]:
                    best = (float(t0[j]), int(cells.solid[idx[j]]))
        if best is None or best[0] > 0:
            for s in self.meshes:
                if (
                    np.all(p >= s.lo)
                    and np.all(p <= s.hi)
                    and abs(winding_numbers(p[None], s.vertices, s.faces)[0]) > MESH_INSIDE
                ):
                    return 0.0, s.index
        return best

    def blocked(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """(n,) bool: ``first_hit(p[i], q[i], 0)`` is not None, batched (see the module docstring).

        Args:
            p, q: (n, 3) float64 endpoints, at most a few hundred rows (memory grows with n).
        """
        seg_lo, seg_hi = np.minimum(p, q), np.maximum(p, q)
        out = np.zeros(len(p), dtype=bool)
        alone = np.zeros(len(p), dtype=bool)  # rows with too many candidates: one at a time
        for cells in (self.cells, self.slabs):
            if not len(cells) or not len(p):
                continue
            idx = cells.near(seg_lo.min(axis=0), seg_hi.max(axis=0))
            if not len(idx):
                continue
            near = _boxes_meet(seg_lo, seg_hi, blo=cells.lo[idx], bhi=cells.hi[idx])
            alone |= near.sum(axis=1) > MAX_ROW_CELLS
            near &= ~(out | alone)[:, None]
            rows, cols = np.nonzero(near)
            for k in range(0, len(rows), PAIR_CHUNK):
                r, c = rows[k : k + PAIR_CHUNK], idx[cols[k : k + PAIR_CHUNK]]
                out[r[segment_hits(p[r], q[r], cells.planes[c])]] = True
        for i in np.flatnonzero(alone & ~out):
            out[i] = self.first_hit(p[i], q[i], 0.0) is not None
        for s in self.meshes:
            m = ~out & np.all(p >= s.lo, axis=1) & np.all(p <= s.hi, axis=1)
            if m.any():
                w = winding_numbers(p[m], s.vertices, s.faces)
                out[np.flatnonzero(m)[np.abs(w) > MESH_INSIDE]] = True
        return out

    def deep_point(self, p3: np.ndarray, q3: np.ndarray, margin: float) -> bool:
        """A point of p3->q3 ((3,) float64) whose ``margin``-ball lies inside one obstacle, or
        a transversal crossing of a surface triangle with the margin (``robust_crossing``).
        """
        lo, hi = np.minimum(p3, q3), np.maximum(p3, q3)
        for cells, idx in self.candidates(p3, q3, 0.0):
            if cells is self.slabs or len(idx) == 0:
                continue
            if clip_segment(p3, q3, cells.planes[idx], offset=-float(margin))[0].any():
                return True
        for hf in self.heightfields:
            if _terrain_deep_point(hf, p3, q3, margin=float(margin)):
                return True
        for s in self.meshes:
            if not (np.all(s.lo <= hi) and np.all(s.hi >= lo)):
                continue
            if self._mesh_deep_point(s, p3, q3, margin=float(margin)):
                return True
        if self.surfaces:  # a surface has no interior: a transversal crossing instead
            idx = self.slabs.near(lo, hi)
            idx = idx[np.isin(self.slabs.solid[idx], [s.index for s in self.surfaces])]
            if robust_crossing(p3, q3, self.slabs.planes[idx], margin=float(margin)):
                return True
        return False

    def _mesh_deep_point(self, s: Solid, p: np.ndarray, q: np.ndarray, *, margin: float) -> bool:
        """A point of p->q between two surface crossings, inside the mesh, margin-far from it."""
        own = self.slabs.solid == s.index
        planes = self.slabs.planes[own]
        hit, t0, _ = clip_segment(p, q, planes, offset=0.0)
        ts = np.unique(np.concatenate([[0.0, 1.0], t0[hit]]))
        cand = np.concatenate([ts, (ts[:-1] + ts[1:]) / 2])
        x = p + cand[:, None] * (q - p)
        w = np.abs(winding_numbers(x, s.vertices, s.faces))
        x = x[w > 0.75]
        if len(x) == 0:
            return False
        close = np.zeros(len(x), dtype=bool)
        for k in range(0, len(planes), 4096):
            close |= points_in_cells(x, planes[k : k + 4096], margin).any(axis=1)
        return bool((~close).any())


def _terrain_deep_point(hf: Heightfield, p: np.ndarray, q: np.ndarray, *, margin: float) -> bool:
    """A sampled point x of p->q with the box x ± margin under the terrain's cell minima
    (covers segments along the shared faces of terrain prisms).
    """
    for t in np.linspace(0.0, 1.0, 17):
        x = p + t * (q - p)
        if x[2] - margin >= hf.zbot and x[2] + margin <= hf.min_under(x - margin, x + margin):
            return True
    return False


def _boxes_meet(
    alo: np.ndarray, ahi: np.ndarray, *, blo: np.ndarray, bhi: np.ndarray
) -> np.ndarray:
    """(n, m) bool: closed box i of (n, 3) ``alo``/``ahi`` meets box j of (m, 3) ``blo``/``bhi``."""
    out = blo[None, :, 0] <= ahi[:, None, 0]
    for k in range(3):
        if k:
            out &= blo[None, :, k] <= ahi[:, None, k]
        out &= bhi[None, :, k] >= alo[:, None, k]
    return out
