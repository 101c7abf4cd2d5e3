"""Whole-box proofs of :class:`envs.monitoring.AtomMonitor`: boxes around a drone from whose
every point a remembered proof (a blocking convex piece, a PARTIAL witness pair) still holds,
so that inside them the atom keeps its value without a test.
"""

from __future__ import annotations

import numpy as np

from planner.core.geometry import Box, lift_points
from planner.world import World
from planner.world.segments import PlaneSet, segment_hits

FREE_BOX = 0.15  # m, half-size of the box around a drone whose hull to R is tried first
HIDDEN_BOX = 0.25  # m, half-size of the box around a hidden drone tried for a whole-box proof
WITNESS_BOXES = (0.6, FREE_BOX)  # m, half-sizes tried for a PARTIAL witness pair's box


class ProofBoxes:
    """The box proofs (a mixin of ``AtomMonitor``: its ``world``, convex ``_pieces`` and
    ``_lifted_corners`` cache).
    """

    world: World
    _pieces: PlaneSet
    _lifted_corners: dict[Box, np.ndarray]

    def _box_corners(self, box: Box) -> np.ndarray:
        """(8, 3) float64 corners of the region (lifted to 3D), cached."""
        c = self._lifted_corners.get(box)
        if c is None:
            c = self._lifted_corners[box] = lift_points(box.corners())
        return c

    def _occluders_block(self, points, boxes, pieces) -> np.ndarray:
        """(m,) bool, exact: piece ``pieces[i]`` meets the segments from ``points[i]`` to every
        corner of ``boxes[i]`` (hence every segment from the point to the box).
        """
        c = [self._box_corners(b) for b in boxes]
        k = len(c[0])
        P = np.repeat(lift_points(np.asarray(points, dtype=np.float64)), k, axis=0)
        Q = np.concatenate(c)
        planes = np.repeat(self._pieces.planes[np.asarray(pieces, dtype=np.int64)], k, axis=0)
        return np.asarray(segment_hits(P, Q, planes).reshape(-1, k).all(axis=1))

    def _hidden_box(self, p: np.ndarray, box: Box, memo: dict) -> None:
        """Remember a box around p from whose every point ``memo["occluder"]`` blocks every
        segment to ``box``, if the one of half-size ``HIDDEN_BOX`` is: the piece meets the
        segments from each of its corners to each corner of R (the starts x whose segment to
        a fixed corner meets a convex piece form a convex set, and so do the ends).
        """
        grown = Box.of(p - HIDDEN_BOX, p + HIDDEN_BOX)
        starts = grown.corners()
        piece = memo["occluder"]
        ok = self._occluders_block(starts, [box] * len(starts), [piece] * len(starts))
        memo.pop("hidden_box", None)
        if ok.all():
            memo["hidden_box"] = (grown.lo_arr.tolist(), grown.hi_arr.tolist())

    def _witness_box(self, p: np.ndarray, memo: dict) -> None:
        """Remember a box around p from whose every point the free witness is free (the hull
        of the box and the witness point is) and the blocked one blocked (one convex piece
        meets the segments from every box corner to it), trying the half-sizes
        ``WITNESS_BOXES`` largest first; else do not try again inside the smallest box. The
        box only saves the two witness tests (inside it they would pass), so the values and
        the ray sampler's stream do not depend on which box is found.
        """
        memo.pop("witness_box", None)
        for half in WITNESS_BOXES:
            grown = Box.of(p - half, p + half)
            box = (grown.lo_arr.tolist(), grown.hi_arr.tolist())
            memo["witness_tried"] = box
            if self._witness_holds(grown, memo["witness"]):
                memo["witness_box"] = box
                return

    def _witness_holds(self, grown: Box, witness: tuple[np.ndarray, np.ndarray]) -> bool:
        """From every point of ``grown`` the free witness is free and the blocked one blocked."""
        free, blocked = witness
        if not self.world.hull_free(grown, Box.point(free)):
            return False
        starts = lift_points(grown.corners())
        end = lift_points(np.asarray(blocked, dtype=np.float64)[None, :])[0]
        cand = self._pieces.near(np.minimum(starts.min(0), end), np.maximum(starts.max(0), end))
        k = len(starts)
        for s in range(0, len(cand), 64):
            chunk = cand[s : s + 64]
            planes = np.repeat(self._pieces.planes[chunk], k, axis=0)
            P = np.tile(starts, (len(chunk), 1))
            Q = np.repeat(end[None, :], len(P), axis=0)
            if segment_hits(P, Q, planes).reshape(-1, k).all(axis=1).any():
                return True
        return False

    def _find_occluder(self, p: np.ndarray, box: Box) -> int | None:
        """A convex piece blocking every segment from p to ``box`` (exact), or None."""
        c = self._box_corners(box)
        p3 = lift_points(p[None, :])[0]
        cand = self._pieces.near(np.minimum(p3, c.min(0)), np.maximum(p3, c.max(0)))
        if len(cand) == 0:
            return None
        full = np.flatnonzero(self._occluders_block([p] * len(cand), [box] * len(cand), cand))
        return int(cand[full[0]]) if len(full) else None
