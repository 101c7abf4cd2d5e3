"""FCL collision against a large terrain: the surface in square tiles, each built on first use.

One FCL BVH over the two million triangles of a 1024 x 1024 terrain takes 20+ s to build; a
query (a cell box, a visibility hull) meets few tiles, and a tile whose highest vertex lies
below the query's bounds cannot touch it. Tiles hold the top triangles of ``TILE`` x ``TILE``
grid squares; the side skirts and the bottom form one more object, always built. Together
they are exactly the solid's triangles, so a query touches the tiles iff it touches the solid.
"""

from __future__ import annotations

import fcl
import numpy as np

from planner.core.geometry import Solid
from planner.world.terrain import Heightfield

TILE = 64  # grid squares per tile side (8192 triangles)


def bvh_object(vertices: np.ndarray, faces: np.ndarray) -> fcl.CollisionObject:
    """An FCL BVH collision object of (n, 3) float64 vertices and (m, 3) int64 faces."""
    m = fcl.BVHModel()
    m.beginModel(len(vertices), len(faces))
    m.addSubModel(np.asarray(vertices, np.float64), np.asarray(faces, np.int64))
    m.endModel()
    return fcl.CollisionObject(m, fcl.Transform())


def _compact_bvh(vertices: np.ndarray, faces: np.ndarray) -> fcl.CollisionObject:
    """``bvh_object`` of the faces with only the vertices they use."""
    used, local = np.unique(faces, return_inverse=True)
    return bvh_object(vertices[used], local.reshape(-1, 3))


class TerrainFCL:
    """Lazily tiled FCL objects of a heightmap solid (``planner.world.terrain`` face layout:
    two top triangles per grid square, row-major, then the skirts and the bottom fan).
    """

    def __init__(self, solid: Solid, hf: Heightfield) -> None:
        self.solid = solid
        nx, ny = hf.nx - 1, hf.ny - 1  # squares
        self.nsq = (nx, ny)
        ti = np.arange(0, nx, TILE)
        tj = np.arange(0, ny, TILE)
        self.tiles = [(int(j), int(i)) for j in tj for i in ti]
        lo, hi = [], []
        for j, i in self.tiles:
            j1, i1 = min(j + TILE, ny), min(i + TILE, nx)
            lo.append([hf.x0 + i * hf.dx, hf.y0 + j * hf.dy, float(hf.cell_min[j:j1, i:i1].min())])
            hi.append(
                [hf.x0 + i1 * hf.dx, hf.y0 + j1 * hf.dy, float(hf.cell_max[j:j1, i:i1].max())]
            )
        self.lo, self.hi = np.array(lo), np.array(hi)
        self.built: dict[int, fcl.CollisionObject] = {}
        self.sides = _compact_bvh(solid.vertices, solid.faces[2 * nx * ny :])

    def _tile(self, t: int) -> fcl.CollisionObject:
        if t not in self.built:
            j, i = self.tiles[t]
            nx, ny = self.nsq
            jj, ii = np.mgrid[j : min(j + TILE, ny), i : min(i + TILE, nx)]
            sq = (jj * nx + ii).ravel()
            faces = self.solid.faces[np.stack([2 * sq, 2 * sq + 1], axis=1).ravel()]
            self.built[t] = _compact_bvh(self.solid.vertices, faces)
        return self.built[t]

    def touches(self, obj: fcl.CollisionObject, request, *, lo: np.ndarray, hi: np.ndarray) -> bool:
        """Whether ``obj`` (bounds [lo, hi]) meets any triangle of the terrain solid."""
        res = fcl.CollisionResult()
        fcl.collide(obj, self.sides, request, res)
        if res.is_collision:
            return True
        m = np.all(self.lo <= hi, axis=1) & np.all(self.hi >= lo, axis=1)
        for t in np.flatnonzero(m):
            res = fcl.CollisionResult()
            fcl.collide(obj, self._tile(int(t)), request, res)
            if res.is_collision:
                return True
        return False
