"""The cells of a round's problems and their adjacency, beyond the lattice's leaf graph.

Two additions to the octree's leaf adjacency (``Lattice.neighbors``):

* **Split free cells stay cells** (:meth:`CellGraph.split_free`): a plan through a coarse free
  cell is a plan on a coarser lattice, which refinement must not lose (``planner.solve``
  docstring). They get their own adjacency (cells with disjoint interiors sharing a face of
  positive area) and their overlaps (the cells inside them), which keep robots apart.
* **Sealed faces** (:meth:`CellGraph.crossable`): in the optimistic problem a MIXED cell above
  max depth is passable, because some sub-cell of it might be free. A move between two cells
  crosses their shared face F. On any refinement, a move between sub-cells a' (in cell A) and
  b' crosses a patch of F that belongs to both, and a' and b' are free, so neither meets an
  obstacle. Every sub-cell of A that touches F contains the box "its patch of F x one
  max-depth cell thickness into A" (the smallest cell is that thick), which lies in the *slab*
  "F x one max-depth thickness into A". So when that slab lies inside obstacles
  (``World.box_inside``: proven), no free sub-cell of A touches F and no refined plan crosses
  F from A: the optimistic edge A-B may be dropped without losing any refined plan. This is
  what keeps a wall of coarse MIXED cells from being split cell by cell to max depth, hunting
  for a passage that is not there.
"""

from __future__ import annotations

from planner.core.geometry import Box
from planner.lattice import Lattice

Graph = tuple[set[int], dict[int, set[int]], dict[int, set[int]]]


class CellGraph:
    """Split free cells and sealed faces over a lattice that only grows (cached).

    Args:
        lattice: the octree, refined in place by the planner.
        radii: the robots' radii.
    """

    def __init__(self, lattice: Lattice, radii: tuple[float, ...]) -> None:
        self.lattice = lattice
        self.radii = radii
        self._key = -1
        self._graph: Graph = (set(), {}, {})
        self._sealed: dict[tuple[int, int], bool] = {}

    def split_free(self) -> Graph:
        """Split cells free for some robot, their extra adjacency and their overlaps."""
        lat = self.lattice
        if self._key != lat.cell_count:  # the lattice only grows, by subdivision
            inner = {
                c
                for c in range(lat.cell_count)
                if not lat.is_leaf(c) and any(lat.is_free(c, r) for r in self.radii)
            }
            self._graph = (inner, *self._adjacency(inner))
            self._key = lat.cell_count
        return self._graph

    def _adjacency(self, inner: set[int]) -> tuple[dict[int, set[int]], dict[int, set[int]]]:
        """Extra adjacency and the overlaps of split cells kept as whole cells (``inner``)."""
        lat = self.lattice
        extra: dict[int, set[int]] = {c: set() for c in inner}
        over: dict[int, set[int]] = {c: set() for c in inner}
        for p in inner:
            cand: set[int] = set()
            for leaf in lat.leaves_under(p):
                over[p].add(leaf)
                over.setdefault(leaf, set()).add(p)
                for n in lat.neighbors(leaf):
                    if not lat.is_ancestor(p, n):
                        cand.add(n)
                        cand.update(a for a in lat.ancestors(n) if a in inner)
            for q in inner:
                if q != p and lat.is_ancestor(p, q):
                    over[p].add(q)
                    over[q].add(p)
            for m in cand:
                if not (lat.is_ancestor(m, p) or lat.is_ancestor(p, m)) and touch(lat, p, m):
                    extra[p].add(m)
                    extra.setdefault(m, set()).add(p)
        return extra, over

    def crossable(self, a: int, b: int) -> bool:
        """False only if no refined plan can move between cells ``a`` and ``b`` (module
        docstring: a sealed slab on either side of their shared face).
        """
        key = (a, b) if a < b else (b, a)
        if key not in self._sealed:
            self._sealed[key] = self._sealed_side(a, b) or self._sealed_side(b, a)
        return not self._sealed[key]

    def _sealed_side(self, a: int, b: int) -> bool:
        """The slab one max-depth cell thick inside ``a`` along its face with ``b`` is
        inside obstacles.
        """
        lat = self.lattice
        if lat.depth(a) >= lat.max_depth or lat.is_free(a, min(self.radii)):
            return False  # a free cell, or a mixed one that is its own only refinement
        slab = face_slab(lat, a, b)
        return slab is not None and lat.world.box_inside(slab)


def face_slab(lat: Lattice, a: int, b: int) -> Box | None:
    """The shared face of cells ``a`` and ``b`` thickened one max-depth cell into ``a``, or
    None when they do not share a face of positive area.
    """
    alo, ahi = lat.grid_box(a)
    blo, bhi = lat.grid_box(b)
    if not touch(lat, a, b):
        return None
    lo, hi = list(alo), list(ahi)
    for i in range(len(alo)):
        if ahi[i] == blo[i]:  # b above a along axis i
            lo[i], hi[i] = ahi[i] - 1, ahi[i]
        elif bhi[i] == alo[i]:
            lo[i], hi[i] = alo[i], alo[i] + 1
        else:
            lo[i], hi[i] = max(alo[i], blo[i]), min(ahi[i], bhi[i])
    return lat.grid_to_box(lo, hi)


def touch(lat: Lattice, a: int, b: int) -> bool:
    """Cells with disjoint interiors that share a face of positive (d-1)-area."""
    alo, ahi = lat.grid_box(a)
    blo, bhi = lat.grid_box(b)
    touching = 0
    for i in range(len(alo)):
        if ahi[i] == blo[i] or bhi[i] == alo[i]:
            touching += 1
        elif min(ahi[i], bhi[i]) <= max(alo[i], blo[i]):
            return False
    return touching == 1
