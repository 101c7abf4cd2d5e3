"""Batched float32 segment casting with embree (embreex 4.4): a fast guess, never a proof.

Pitfalls handled here: ``run(..., query="OCCLUDED")`` returns 0 (the geometry id)
on a hit and -1 on a miss; a ray is the segment ``o + t d, t in [0, dists]`` only when
``dists`` is passed; grazing rays may read either way in float32.
"""

from __future__ import annotations

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh


class RayCaster:
    """All triangles of a world in one robust embree scene.

    Args:
        vertices: (n, 3) float64 vertices.
        faces: (m, 3) int64 outward triangles.
    """

    def __init__(self, vertices: np.ndarray, faces: np.ndarray) -> None:
        self.empty = len(faces) == 0
        self._scene = rtcore_scene.EmbreeScene(robust=True)
        if not self.empty:
            self._mesh = TriangleMesh(
                self._scene,
                np.ascontiguousarray(vertices, dtype=np.float32),
                np.ascontiguousarray(faces, dtype=np.int32),
            )

    def occluded(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(n,) bool: the segment o + t d, t in [0, 1], meets a triangle.

        Args:
            origins, dirs: (n, 3) float arrays (cast to float32).
        """
        n = len(origins)
        if self.empty or n == 0:
            return np.zeros(n, dtype=bool)
        o = np.ascontiguousarray(origins, dtype=np.float32)
        d = np.ascontiguousarray(dirs, dtype=np.float32)
        res = self._scene.run(o, d, dists=np.ones(n, dtype=np.float32), query="OCCLUDED")
        return np.asarray(res) != -1

    def first_triangle(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(n,) int64: the index of the first triangle the segment o + t d, t in [0, 1], hits
        (float32 guess), or -1.
        """
        n = len(origins)
        if self.empty or n == 0:
            return np.full(n, -1, dtype=np.int64)
        o = np.ascontiguousarray(origins, dtype=np.float32)
        d = np.ascontiguousarray(dirs, dtype=np.float32)
        out = self._scene.run(o, d, dists=np.ones(n, dtype=np.float32), output=True)
        return np.where(np.asarray(out["geomID"]) != -1, np.asarray(out["primID"]), -1).astype(
            np.int64
        )

    def inside(self, origins: np.ndarray, dirs: np.ndarray) -> np.ndarray:
        """(n,) bool guess that each origin lies inside a solid: the first triangle hit along
        the (unbounded) ray o + t d is one the ray leaves through (outward normal along d).
        """
        n = len(origins)
        if self.empty or n == 0:
            return np.zeros(n, dtype=bool)
        o = np.ascontiguousarray(origins, dtype=np.float32)
        d = np.ascontiguousarray(dirs, dtype=np.float32)
        out = self._scene.run(o, d, output=True)
        hit = np.asarray(out["geomID"]) != -1
        ng = np.asarray(out["Ng"], dtype=np.float64)
        return hit & (np.einsum("ij,ij->i", ng, d.astype(np.float64)) > 0)
