"""Octree (quadtree in 2D) over the world bounds: cells, free/blocked status, face adjacency.

Every cell is stored with integer grid coordinates at the ``max_depth`` resolution
(``2**max_depth`` steps per axis). Its float ``Box`` takes its corners from one coordinate table
per axis, so two cells that share a grid line share the exact same float coordinate and
``Box.shared_face`` agrees with the integer adjacency test. Adjacency is kept for leaves only
and updated incrementally on every ``subdivide`` (Algorithm 3, line 1); it is never rebuilt.

User regions are not cells: they are visibility targets and are never subdivided.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from itertools import product
from typing import Any

from planner.core.geometry import Box
from planner.world import Occupancy

_FREE, _BLOCKED, _MIXED = "free", "blocked", "mixed"
MAX_DEPTH_LIMIT = 16  # coordinate tables hold 2**max_depth + 1 floats per axis


@dataclass(frozen=True, slots=True, kw_only=True)
class Cell:
    """One octree node.

    Attributes:
        id: index in creation order (the root is 0; children of a cell get consecutive ids in
            ``Box.split`` order).
        box: closed box in scene dimensions.
        depth: 0 for the root.
        parent: id of the parent, None for the root.
    """

    id: int
    box: Box
    depth: int
    parent: int | None


def _occ_kind(occ: Any) -> str:
    """``Occupancy`` member -> "free" | "blocked" | "mixed" (its enum value)."""
    kind = getattr(occ, "value", occ)
    if kind not in (_FREE, _BLOCKED, _MIXED):
        raise ValueError(f"box_occupancy returned {occ!r}, expected an Occupancy")
    return kind


class Lattice:
    """Visibility-lattice cells: an octree (2D: quadtree) over ``world.scene.bounds``.

    Construction splits uniformly to ``base_depth``, then splits every leaf that is MIXED for
    some radius in ``radii`` (or whose status differs between radii) until ``mixed_depth``
    (default ``max_depth``).

    Args:
        world: anything with ``scene.dimensions``, ``scene.bounds`` and
            ``box_occupancy(box, *, radius) -> Occupancy`` (normally ``planner.world.World``).
        radii: robot radii (m) the free-space split must resolve; may be empty.
        base_depth: uniform depth of the initial lattice, 0 <= base_depth <= max_depth.
        max_depth: no cell is ever split below this depth (at most 16).
        mixed_depth: MIXED cells are split eagerly down to this depth (default ``max_depth``);
            below it they stay MIXED leaves until refinement asks for them (lazy, Algorithm 3).

    Attributes:
        world, dimensions, bounds, radii, base_depth, max_depth.
        nodes_processed: every cell ever created, the root included (paper, Table 1).
        occupancy_queries: calls made to ``world.box_occupancy``.
    """

    def __init__(
        self,
        world: Any,
        *,
        radii: Sequence[float],
        base_depth: int,
        max_depth: int,
        mixed_depth: int | None = None,
    ) -> None:
        scene = world.scene
        self.world = world
        self.dimensions: int = int(scene.dimensions)
        self.bounds: Box = scene.bounds
        if self.dimensions not in (2, 3) or self.bounds.dims != self.dimensions:
            raise ValueError(f"bounds {self.bounds} do not match dimensions {self.dimensions}")
        if not 0 <= max_depth <= MAX_DEPTH_LIMIT:
            raise ValueError(f"max_depth must be in [0, {MAX_DEPTH_LIMIT}], got {max_depth}")
        if not 0 <= base_depth <= max_depth:
            raise ValueError(f"base_depth must be in [0, max_depth={max_depth}], got {base_depth}")
        radii = tuple(sorted({float(r) for r in radii}))
        if any(r < 0 for r in radii):
            raise ValueError(f"radii must be >= 0, got {radii}")
        self.radii: tuple[float, ...] = radii
        self.base_depth = int(base_depth)
        self.max_depth = int(max_depth)
        self.mixed_depth = self.max_depth if mixed_depth is None else int(mixed_depth)
        if not self.base_depth <= self.mixed_depth <= self.max_depth:
            raise ValueError(
                f"mixed_depth must be in [base_depth, max_depth], got {self.mixed_depth}"
            )
        n = 1 << self.max_depth
        self._coords: list[list[float]] = []
        for lo, hi in zip(self.bounds.lo, self.bounds.hi):
            if not hi > lo:
                raise ValueError(f"bounds must have positive extent, got {self.bounds}")
            col = [lo + (hi - lo) * k / n for k in range(n)] + [hi]
            if any(b <= a for a, b in zip(col, col[1:])):
                raise ValueError(f"bounds {self.bounds} too small for max_depth {max_depth}")
            self._coords.append(col)
        self._ilo: list[tuple[int, ...]] = []
        self._ihi: list[tuple[int, ...]] = []
        self._cells: list[Cell] = []
        self._children: list[tuple[int, ...] | None] = []
        self._adj: dict[int, set[int]] = {}
        self._occ: dict[float, dict[int, str]] = {}
        self._by_depth: dict[int, list[int]] = {}
        self.occupancy_queries = 0
        self._new_cell((0,) * self.dimensions, (n,) * self.dimensions, depth=0, parent=None)
        self._adj[0] = set()
        self._build()

    # ------------------------------------------------------------------ construction
    def _new_cell(self, ilo: tuple[int, ...], ihi: tuple[int, ...], *, depth: int, parent) -> int:
        cid = len(self._cells)
        box = self.grid_to_box(ilo, ihi)
        self._cells.append(Cell(id=cid, box=box, depth=depth, parent=parent))
        self._ilo.append(ilo)
        self._ihi.append(ihi)
        self._children.append(None)
        self._by_depth.setdefault(depth, []).append(cid)
        return cid

    def _build(self) -> None:
        frontier = [0]
        for _ in range(self.base_depth):
            frontier = [c for cid in frontier for c in self.subdivide(cid)]
        while frontier:
            nxt: list[int] = []
            for cid in frontier:
                if self._cells[cid].depth < self.mixed_depth and self._needs_split(cid):
                    nxt.extend(self.subdivide(cid))
            frontier = nxt

    def _needs_split(self, cid: int) -> bool:
        kinds = {self._kind(cid, r) for r in self.radii}
        return _MIXED in kinds or len(kinds) > 1

    # ------------------------------------------------------------------ occupancy
    def _kind(self, cid: int, radius: float) -> str:
        radius = float(radius)
        cache = self._occ.setdefault(radius, {})
        kind = cache.get(cid)
        if kind is None:
            parent = self._cells[cid].parent
            pk = cache.get(parent) if parent is not None else None
            if pk in (_FREE, _BLOCKED):  # a subset of a free (blocked) box is free (blocked)
                kind = pk
            else:
                self.occupancy_queries += 1
                kind = _occ_kind(self.world.box_occupancy(self._cells[cid].box, radius=radius))
            cache[cid] = kind
        return kind

    def occupancy(self, cid: int, radius: float = 0.0) -> Occupancy:
        """The world's ``Occupancy`` of the cell for a robot of this radius (cached)."""
        return Occupancy(self._kind(cid, radius))

    def is_free(self, cid: int, radius: float = 0.0) -> bool:
        """True if a robot of this radius (m) may occupy the whole cell (cached per radius)."""
        return self._kind(cid, radius) == _FREE

    def is_blocked(self, cid: int) -> bool:
        """True if the cell lies entirely inside obstacles."""
        return self._kind(cid, 0.0) == _BLOCKED

    # ------------------------------------------------------------------ tree queries
    def cell(self, cid: int) -> Cell:
        return self._cells[cid]

    def box(self, cid: int) -> Box:
        return self._cells[cid].box

    def depth(self, cid: int) -> int:
        return self._cells[cid].depth

    def parent(self, cid: int) -> int | None:
        return self._cells[cid].parent

    def children(self, cid: int) -> tuple[int, ...]:
        """Children ids (empty for a leaf)."""
        return self._children[cid] or ()

    def is_leaf(self, cid: int) -> bool:
        return self._children[cid] is None

    def ancestors(self, cid: int) -> list[int]:
        """Strict ancestors, nearest first (parent, grandparent, ..., root)."""
        out = []
        p = self._cells[cid].parent
        while p is not None:
            out.append(p)
            p = self._cells[p].parent
        return out

    def path_of(self, cid: int) -> list[int]:
        """Ids from the root down to ``cid`` (inclusive)."""
        return [*reversed(self.ancestors(cid)), cid]

    def is_ancestor(self, a: int, b: int) -> bool:
        """True if cell ``a`` contains cell ``b`` in the tree (a == b counts)."""
        da, db = self._cells[a].depth, self._cells[b].depth
        while db > da:
            b = self._cells[b].parent  # type: ignore[assignment]
            db -= 1
        return a == b

    def leaves(self) -> list[int]:
        """All leaf ids, ascending; they partition the bounds."""
        return sorted(self._adj)

    @property
    def leaf_count(self) -> int:
        return len(self._adj)

    @property
    def cell_count(self) -> int:
        return len(self._cells)

    @property
    def nodes_processed(self) -> int:
        return len(self._cells)

    def __len__(self) -> int:
        return len(self._cells)

    def __iter__(self) -> Iterator[Cell]:
        return iter(self._cells)

    def leaves_under(self, cid: int) -> list[int]:
        """Leaves of the subtree rooted at ``cid`` (``[cid]`` for a leaf), ascending."""
        return self._leaves_from(cid, None)

    def cells_at_depth(self, depth: int, *, leaves_only: bool = False) -> list[int]:
        """Ids of every cell created at ``depth`` (optionally only current leaves), ascending."""
        ids = self._by_depth.get(depth, [])
        return [c for c in ids if self._children[c] is None] if leaves_only else list(ids)

    def free_leaves(self, radius: float = 0.0) -> list[int]:
        """Leaves a robot of this radius may occupy, ascending."""
        return [c for c in self.leaves() if self.is_free(c, radius)]

    def grid_to_box(self, ilo, ihi) -> Box:
        """The box with these integer corners on the ``2**max_depth`` grid."""
        return Box(
            tuple(self._coords[i][k] for i, k in enumerate(ilo)),
            tuple(self._coords[i][k] for i, k in enumerate(ihi)),
        )

    def grid_box(self, cid: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """Integer corners of the cell on the ``2**max_depth`` grid."""
        return self._ilo[cid], self._ihi[cid]

    # ------------------------------------------------------------------ adjacency
    def neighbors(self, cid: int) -> frozenset[int]:
        """Leaves sharing a face of positive (d-1)-area with leaf ``cid`` (free or not)."""
        try:
            return frozenset(self._adj[cid])
        except KeyError:
            raise ValueError(f"cell {cid} is not a leaf") from None

    def free_neighbors(self, cid: int, radius: float = 0.0) -> frozenset[int]:
        """Neighbours a robot of this radius may occupy."""
        return frozenset(n for n in self.neighbors(cid) if self.is_free(n, radius))

    def subdivide(self, cid: int) -> list[int]:
        """Split leaf ``cid`` into 2**d children; update adjacency incrementally.

        Children adjacency = the sibling faces + the parent's former neighbours whose face
        meets the child's side; the parent leaves the leaf set. Occupancy of the children is
        computed lazily (and inferred from a FREE/BLOCKED parent).

        Returns:
            The children ids, in ``Box.split`` order.

        Raises:
            ValueError: if ``cid`` is not a leaf or is at ``max_depth``.
        """
        if cid not in self._adj:
            raise ValueError(f"cell {cid} is not a leaf")
        depth = self._cells[cid].depth
        if depth >= self.max_depth:
            raise ValueError(f"cell {cid} is at max_depth {self.max_depth}")
        d = self.dimensions
        plo, phi = self._ilo[cid], self._ihi[cid]
        mid = tuple((a + b) >> 1 for a, b in zip(plo, phi))
        kids: list[int] = []
        bits = list(product((0, 1), repeat=d))
        for choice in bits:
            lo = tuple(plo[i] if c == 0 else mid[i] for i, c in enumerate(choice))
            hi = tuple(mid[i] if c == 0 else phi[i] for i, c in enumerate(choice))
            kids.append(self._new_cell(lo, hi, depth=depth + 1, parent=cid))
        self._children[cid] = tuple(kids)
        index = {choice: k for choice, k in zip(bits, kids)}
        adj = self._adj
        for choice, k in zip(bits, kids):
            adj[k] = {index[choice[:i] + (1 - choice[i],) + choice[i + 1 :]] for i in range(d)}
        for n in adj.pop(cid):
            nset = adj[n]
            nset.discard(cid)
            for k in self._facing_children(n, split=(plo, phi, mid), index=index):
                adj[k].add(n)
                nset.add(k)
        return kids

    def _facing_children(self, n: int, *, split, index) -> list[int]:
        """Children of the split cell (``split``: grid plo..phi, midpoint mid) that share a face
        with n.
        """
        plo, phi, mid = split
        nlo, nhi = self._ilo[n], self._ihi[n]
        options: list[tuple[int, ...]] = []
        for i in range(self.dimensions):
            if nhi[i] == plo[i]:
                options.append((0,))
            elif nlo[i] == phi[i]:
                options.append((1,))
            else:
                sides = []
                if nlo[i] < mid[i]:
                    sides.append(0)
                if nhi[i] > mid[i]:
                    sides.append(1)
                options.append(tuple(sides))
        return [index[choice] for choice in product(*options)]

    # ------------------------------------------------------------------ point location
    def locate(self, point) -> int:
        """The leaf containing ``point`` (closed boxes; lowest id when on a shared face).

        Raises:
            ValueError: if the point has the wrong dimension or lies outside the bounds.
        """
        p = [float(v) for v in point]
        if len(p) != self.dimensions:
            raise ValueError(f"point {tuple(p)} must have {self.dimensions} coordinates")
        n = 1 << self.max_depth
        ranges = []
        for i, x in enumerate(p):
            col = self._coords[i]
            if not col[0] <= x <= col[-1]:
                raise ValueError(f"point {tuple(p)} lies outside the bounds {self.bounds}")
            k_hi = min(bisect_right(col, x) - 1, n - 1)
            k_lo = max(bisect_left(col, x) - 1, 0)
            ranges.append((k_lo, k_hi))  # grid cells k with col[k] <= x <= col[k+1]
        d = self.dimensions
        found: list[int] = []
        stack = [0]
        while stack:
            c = stack.pop()
            kids = self._children[c]
            if kids is None:
                found.append(c)
                continue
            lo, hi = self._ilo[c], self._ihi[c]
            index = [0]
            for i in range(d):  # children are in product((0, 1), repeat=d) order
                mid = (lo[i] + hi[i]) >> 1
                k_lo, k_hi = ranges[i]
                bits = (0,) * (k_lo < mid) + (1,) * (k_hi >= mid)
                index = [2 * j + b for j in index for b in bits]
            stack.extend(kids[j] for j in index)
        return min(found)

    def leaves_meeting(self, box: Box) -> list[int]:
        """Leaves whose (closed) box meets ``box`` (closed), ascending."""
        return self._leaves_from(0, box)

    def _leaves_from(self, root: int, box: Box | None) -> list[int]:
        """Leaves under ``root`` whose box meets ``box`` (all of them when None), ascending."""
        out, stack = [], [root]
        while stack:
            c = stack.pop()
            if box is not None and not self._cells[c].box.intersects(box):
                continue
            kids = self._children[c]
            if kids is None:
                out.append(c)
            else:
                stack.extend(kids)
        return sorted(out)
