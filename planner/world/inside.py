"""Proofs that a box lies inside the obstacles (``Occupancy.BLOCKED``), for unions of pieces.

A box is inside when it lies in one convex piece (all its corners do), or under the terrain's
minimum surface height over it. A box inside a *union* of pieces (a wall built of several
boxes) is neither: :func:`box_inside` cuts it along the bounds of the pieces that meet it, at
most ``INSIDE_PARTS`` times, and proves each part by itself. Sound: every part is inside the
obstacles, and the parts cover the box.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from planner.core.geometry import Box
from planner.world.segments import PlaneSet, points_in_cells
from planner.world.terrain import Heightfield

INSIDE_PARTS = 16  # parts a box is cut into while proving it inside a union of pieces


def box_inside(
    cells: PlaneSet, heightfields: Sequence[Heightfield], *, lo: np.ndarray, hi: np.ndarray
) -> bool:
    """True only if the (3D) box [lo, hi] lies inside the pieces ``cells`` or the terrain."""
    todo, parts = [(lo, hi)], 0
    while todo:
        plo, phi = todo.pop()
        if _part_inside(cells, heightfields, lo=plo, hi=phi):
            continue
        parts += 1
        cut = _cut(cells, plo, phi)
        if cut is None or parts > INSIDE_PARTS:
            return False
        ax, c = cut
        left, right = phi.copy(), plo.copy()
        left[ax] = right[ax] = c
        todo += [(plo, left), (right, phi)]
    return True


def _part_inside(
    cells: PlaneSet, heightfields: Sequence[Heightfield], *, lo: np.ndarray, hi: np.ndarray
) -> bool:
    """All corners of [lo, hi] in one convex piece, or the box under the terrain."""
    idx = np.flatnonzero(np.all(cells.lo <= lo, axis=1) & np.all(cells.hi >= hi, axis=1))
    if len(idx) and points_in_cells(Box.of(lo, hi).corners(), cells.planes[idx]).all(axis=0).any():
        return True
    return any(lo[2] >= hf.zbot and hi[2] <= hf.min_under(lo, hi) for hf in heightfields)


def _cut(cells: PlaneSet, lo: np.ndarray, hi: np.ndarray) -> tuple[int, float] | None:
    """A bound of a piece meeting [lo, hi] strictly inside it (the widest axis first)."""
    idx = cells.near(lo, hi)
    if not len(idx):
        return None
    for ax in np.argsort(lo - hi, kind="stable"):
        ends = np.concatenate([cells.lo[idx, ax], cells.hi[idx, ax]])
        inner = ends[(ends > lo[ax] + 1e-9) & (ends < hi[ax] - 1e-9)]
        if len(inner):
            mid = (lo[ax] + hi[ax]) / 2.0
            return int(ax), float(inner[np.argmin(np.abs(inner - mid))])
    return None
