"""What an obstacle added at run time invalidates in a lattice and its labels, and nothing else.

Adding an opaque solid box B to the world can only block segments and fill space; nothing
that was blocked or filled becomes free. So (``docs/refinement.md``, "Obstacles added at run
time"):

* **OCCLUDED** labels stay true: every segment was blocked by the old solids, which remain.
* **FULL** labels stay true unless B meets the hull conv(cell ∪ target): every segment between
  the two boxes lies in that hull, so a box missing it blocks none of them. A FULL label whose
  hull (as the FULL test sees it: grown by ``World.delta``) B may meet is dropped.
* **PARTIAL** labels keep their verified blocked segment; they stay true while their verified
  free segment misses B, else they are dropped (the pair may now be OCCLUDED).
* **UNKNOWN** labels (deferred "not FULL" answers included) claim nothing that B can make
  false (a pair that is not FULL stays not FULL) and stay.
* **Occupancy**: the free / blocked / mixed answer of a cell for radius r depends only on the
  solids within r of the cell, so only cells whose box grown by r (plus the world's contact
  margin) meets B are dropped from the cache; they are asked again on their next use. Cells
  that were FREE may now be MIXED or BLOCKED, which the planner handles as for any cell (a
  MIXED cell above max depth is split when a plan needs it).

The hull test here is conservative: B is kept apart from a hull only when their bounding
boxes are disjoint or one facet plane of the hull has B wholly outside it, so a label may be
dropped needlessly (and recomputed), never kept wrongly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.core.geometry import Box, lift_points
from planner.lattice.octree import Lattice
from planner.lattice.store import LabelStore
from planner.visibility import Status
from planner.visibility.geom import EPS, box_planes, corners3, hull_planes, segments_maybe_meet


@dataclass(frozen=True, slots=True)
class Invalidation:
    """What an added box dropped: labels (per status) and cached cell occupancies."""

    full: int = 0
    partial: int = 0
    occupancy: int = 0

    @property
    def labels(self) -> int:
        """Labels dropped (to be recomputed when a plan reads them again)."""
        return self.full + self.partial


def invalidate(lattice: Lattice, store: LabelStore, box: Box) -> Invalidation:
    """Drop from ``lattice`` and ``store`` exactly what the solid ``box`` may have made wrong
    (module docstring). ``lattice.world`` must already hold the box.
    """
    world = lattice.world
    b = box.lifted(obstacle=True)
    lo, hi = b.lo_arr, b.hi_arr
    corners = corners3(lo, hi)
    dropped = {Status.FULL: 0, Status.PARTIAL: 0}
    for key, label in list(store.items()):
        cid, target = key
        if label.status is Status.FULL:
            other = target if isinstance(target, Box) else lattice.box(target)
            wrong = _may_meet_hull(world.hull_points(lattice.box(cid), other), (lo, hi, corners))
        elif label.status is Status.PARTIAL and label.free_segment is not None:
            p, q = (lift_points(np.asarray(v, dtype=np.float64)) for v in label.free_segment)
            wrong = bool(segments_maybe_meet(p[None], q[None], box_planes(lo, hi), grow=EPS)[0])
        else:
            continue
        if wrong:
            store.discard(key)
            dropped[label.status] += 1
    return Invalidation(
        full=dropped[Status.FULL],
        partial=dropped[Status.PARTIAL],
        occupancy=_forget_occupancy(lattice, b, margin=float(world.delta)),
    )


def _may_meet_hull(pts: np.ndarray, box: tuple[np.ndarray, np.ndarray, np.ndarray]) -> bool:
    """False only if the box [lo, hi] misses conv(pts) grown by ``EPS`` (bounding boxes apart,
    or a facet plane of the hull with every corner of the box beyond it).
    """
    lo, hi, corners = box
    if np.any(pts.min(axis=0) > hi + EPS) or np.any(pts.max(axis=0) < lo - EPS):
        return False
    planes = hull_planes(pts, grow=EPS)
    beyond = corners @ planes[:, :3].T - planes[:, 3] > 0.0  # (8, k): corner outside facet
    return not bool(np.any(np.all(beyond, axis=0)))


def _forget_occupancy(lattice: Lattice, box: Box, *, margin: float) -> int:
    """Drop cached occupancies of cells within their radius (+ margin) of ``box`` (3D)."""
    n = 0
    for radius, cache in lattice._occ.items():  # noqa: SLF001 - the lattice's own package
        grown = box.grown(radius + margin + EPS)
        for cid in [c for c in cache if lattice.box(c).lifted().intersects(grown)]:
            del cache[cid]
            n += 1
    return n
