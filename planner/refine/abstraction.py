"""The lattice seen by the planner: three-valued atom values, open literals, SMT problems.

An :class:`Abstraction` joins the octree (``planner.lattice``), its label store and the
formula's atoms. It answers what an atom's value is in given cells (FULL -> True, OCCLUDED ->
False, anything else None), which undetermined literals refinement could still make true
("open"), and builds the two problems of a round: the *pessimistic* one (undetermined literals
are false, every safety rule holds; its plans are real plans) and the *optimistic* one (a
relaxation of every refinement of the lattice; see ``planner.refine.rounds``).

Open literals (``fixed`` is the complement, for undetermined values only):

* ``in(a, R)``: open while a's cell is above max depth (its children may lie inside R).
* positive ``visible``: open while some cell of it is above max depth, or its label is still
  missing; a region literal above max depth is final when ``planner.visibility.never`` proves
  that no sub-cell can be FULL (the vertex lemma). At max depth a label that is not FULL is
  final: FULL is decided exactly by the hull test (Proposition 1), whatever the label's status
  (PARTIAL, UNKNOWN or the hull-only ``deferred``).
* negative ``visible``: open above max depth or while unlabelled; at max depth PARTIAL is
  final (a verified free segment refutes OCCLUDED) and UNKNOWN is final except in the
  *relaxed* problem, which asks whether a better OCCLUDED test could still help.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TypeAlias

from planner.core.geometry import Box
from planner.lattice import LabelStore, Lattice
from planner.ltl import Atom, Formula, Not
from planner.ltl.ast import atoms as formula_atoms
from planner.refine.cellgraph import CellGraph
from planner.scene import Scene
from planner.smt.problem import (
    Problem,
    literal_truth,
    literals,
    reach_distances,
    state_positions,
)
from planner.visibility import Status, context
from planner.visibility.never import never_full

Target: TypeAlias = Box | int


@dataclass
class Work:
    """What one refinement step does: labels to compute (``hull``: only FULL matters) or
    complete, cells to split.
    """

    label: list[tuple[int, Target]] = field(default_factory=list)
    complete: list[tuple[int, Target]] = field(default_factory=list)
    split: set[int] = field(default_factory=set)
    hull: list[tuple[int, Target]] = field(default_factory=list)  # hull test only

    def __bool__(self) -> bool:
        return bool(self.label or self.complete or self.split or self.hull)


class Abstraction:
    """Atom values and SMT problems over a lattice and its labels.

    Args:
        scene: the scene (robots, regions).
        lattice: the octree; refined in place by the caller.
        store: labels over ``lattice``.
        formula: the NNF formula.
        hull_first: atoms that occur only positively get the hull test alone first.
        prune: sealed faces and the vertex lemma (``planner.refine.cellgraph``,
            ``planner.visibility.never``) in the optimistic problem.
    """

    def __init__(
        self,
        scene: Scene,
        lattice: Lattice,
        store: LabelStore,
        *,
        formula: Formula,
        hull_first: bool,
        prune: bool = True,
    ) -> None:
        self.lattice = lattice
        self.store = store
        self.formula = formula
        self.robots = tuple(r.name for r in scene.robots)
        self.radius = {r.name: float(r.radius) for r in scene.robots}
        self.start = {r.name: r.start for r in scene.robots}
        self.regions = {g.name: g.box for g in scene.regions}
        self.atoms = sorted(formula_atoms(formula), key=str)
        self.pairs: dict[Atom, set[tuple[int, int]]] = {
            a: set() for a in self.atoms if self.is_pair(a)
        }
        self.positive_only = positive_only(formula) if hull_first else frozenset()
        self.prune = prune
        self.graph = CellGraph(lattice, tuple(self.radius.values()))
        self.ctx = context(lattice.world)
        self._never: dict[tuple[int, str], bool] = {}

    # -- atoms ----------------------------------------------------------------------------
    def is_pair(self, atom: Atom) -> bool:
        """Robot-robot visibility (two robots' cells decide it)."""
        return atom.pred == "visible" and atom.b in self.robots and atom.b != atom.a

    def target(self, atom: Atom, cells: Mapping[str, int]) -> Target:
        """The region box, or the cell of the other robot, an atom's label is about."""
        if atom.b in self.regions:
            return self.regions[atom.b]
        return cells[atom.b] if atom.b != atom.a else cells[atom.a]

    def value(self, atom: Atom, cells: Mapping[str, int]) -> bool | None:
        """Three-valued value of an atom with its robots in these cells."""
        c = cells[atom.a]
        if atom.pred == "in":
            box, region = self.lattice.box(c), self.regions[atom.b]
            if region.contains_box(box):
                return True
            return False if not box.intersects(region) else None
        label = self.store.get(c, self.target(atom, cells))
        if label is None or label.status not in (Status.FULL, Status.OCCLUDED):
            return None
        return label.status is Status.FULL

    def fixed(self, relaxed: bool) -> Callable[[Atom, bool, Mapping[str, int]], bool]:
        """Undetermined literals no refinement can make true (module docstring)."""

        def fixed(atom: Atom, positive: bool, cells: Mapping[str, int]) -> bool:
            ids = [cells[r] for r in ((atom.a, atom.b) if self.is_pair(atom) else (atom.a,))]
            if any(self.splittable(c) for c in ids):
                return self.prune and positive and self.never_full(atom, ids)
            if atom.pred == "in":
                return True
            label = self.store.get(ids[0], self.target(atom, cells))
            if label is None:
                return False
            if positive:
                return True  # not FULL at max depth: final (Proposition 1)
            return label.status is Status.PARTIAL or not relaxed

        return fixed

    def never_full(self, atom: Atom, ids: list[int]) -> bool:
        """No sub-cell of the robot's cell can be FULL for the region (``never_full``)."""
        if atom.pred != "visible" or len(ids) != 1 or atom.b not in self.regions:
            return False
        key = (ids[0], atom.b)
        if key not in self._never:
            up = self.lattice.parent(ids[0])  # proved for the parent: for every sub-box too
            inherited = up is not None and self._never.get((up, atom.b), False)
            self._never[key] = inherited or never_full(
                self.ctx, self.lattice.box(ids[0]), self.regions[atom.b]
            )
        return self._never[key]

    def pair_values(self, atom: Atom) -> dict[tuple[int, int], bool | None]:
        """Values of a robot-robot atom on its labelled cell pairs (others: undetermined)."""
        return {(c1, c2): self.value(atom, {atom.a: c1, atom.b: c2}) for c1, c2 in self.pairs[atom]}

    def splittable(self, cell: int) -> bool:
        """A leaf above max depth: its values may still change under refinement."""
        return self.lattice.is_leaf(cell) and self.lattice.depth(cell) < self.lattice.max_depth

    def free_starts(self) -> int:
        """Split the leaves holding a start point until they are free for their robot (or at
        max depth); returns the number of splits. Every plan passes through a start cell and
        the pessimistic problem needs a free one, so these splits are ones any round would
        make; made up front, they cost no SMT round each.
        """
        splits, lat = 0, self.lattice
        for r in self.robots:
            point, radius = Box.point(self.start[r]), self.radius[r]
            while todo := [
                c
                for c in lat.leaves_meeting(point)
                if self.splittable(c) and not lat.is_free(c, radius)
            ]:
                for c in todo:
                    self.store.refine(c)
                splits += len(todo)
        return splits

    # -- problems -------------------------------------------------------------------------
    def problem(
        self, *, horizon: int, min_horizon: int, optimistic: bool, relaxed: bool = False
    ) -> Problem | None:
        """The round's pessimistic or optimistic problem; None if a start has no cell."""
        lat = self.lattice
        leaves = lat.leaves()
        inner, extra, over = self.graph.split_free()
        cells, starts = {}, {}
        for r in self.robots:
            ok = [
                c
                for c in leaves
                if lat.is_free(c, self.radius[r])
                or (optimistic and lat.depth(c) < lat.max_depth and not lat.is_blocked(c))
            ]
            ok += sorted(c for c in inner if lat.is_free(c, self.radius[r]))
            point = Box.point(self.start[r])
            st = tuple(c for c in ok if lat.box(c).intersects(point))
            if not st:
                return None
            cells[r], starts[r] = ok, st
        allowed = {c for r in self.robots for c in cells[r]}

        def neighbors(c: int) -> list[int]:
            base = lat.neighbors(c) if lat.is_leaf(c) else frozenset()
            near = (n for n in base | extra.get(c, set()) if n in allowed)
            prune = optimistic and self.prune
            return sorted(n for n in near if not prune or self.graph.crossable(c, n))

        def overlaps(c: int) -> list[int]:
            return sorted(n for n in over.get(c, ()) if n in allowed)

        return Problem(
            robots=self.robots,
            horizon=horizon,
            min_horizon=min_horizon,
            formula=self.formula,
            start=starts,
            cells=cells,
            neighbors=neighbors,
            overlaps=overlaps if inner else None,
            atom_value=self.value,
            pair_values=self.pair_values,
            fixed=self.fixed(relaxed) if optimistic else None,
            # two robots in different children of a cell share it: only cells that cannot be
            # split keep robots apart in a relaxation (planner.refine.rounds docstring)
            exclusive_cells=(lambda c: not self.splittable(c)) if optimistic else None,
        )

    def impossible(self, problem: Problem) -> set[tuple[Atom, bool]]:
        """Literals of ``problem`` (optimistic) that hold in no state the robots can reach.

        Reachability ignores the horizon and open literals are judged as in the relaxed
        problem, so such a literal is false on every plan of every length on every
        refinement; ``planner.ltl.nnf.assume_false`` then may show the formula unsatisfiable.
        """
        reach = {r: _closure(problem, r) for r in self.robots}
        fixed = self.fixed(relaxed=True)
        out = set()
        for atom, positive in literals(problem.formula):
            rs = problem.atom_robots(atom)
            if len(rs) == 1:
                vals = ((self.value(atom, {atom.a: c}), {atom.a: c}) for c in reach[atom.a])
            else:
                a, b = rs
                table = {
                    k: v
                    for k, v in problem.pair_table(atom, reach).items()
                    if k[0] in reach[a] and k[1] in reach[b]
                }
                if len(table) < len(reach[a]) * len(reach[b]):
                    continue  # an unlabelled pair is open
                vals = ((v, {a: c1, b: c2}) for (c1, c2), v in table.items())
            if not any(
                literal_truth(v, positive) or (v is None and not fixed(atom, positive, cs))
                for v, cs in vals
            ):
                out.add((atom, positive))
        return out

    def label_requests(
        self, problem: Problem, robot_pairs: int
    ) -> tuple[list[tuple[int, Target]], list[tuple[int, Target]]]:
        """Labels the pessimistic ``problem`` reads: (hull-only requests, full requests).

        Robot-robot pairs are requested up front only while there are at most
        ``robot_pairs`` of them per atom; beyond, optimistic plans ask for the ones they use.
        """
        reach = {r: reach_distances(problem, r) for r in self.robots}
        free = {r: [c for c in reach[r] if self.lattice.is_free(c, self.radius[r])] for r in reach}
        full: list[tuple[int, Target]] = []
        anyl: list[tuple[int, Target]] = []
        for atom in self.atoms:
            if atom.pred != "visible":
                continue
            if self.is_pair(atom):
                if len(free[atom.a]) * len(free[atom.b]) <= robot_pairs:
                    pairs = {(c1, c2) for c1 in free[atom.a] for c2 in free[atom.b]}
                    self.pairs[atom] |= pairs
                    (full if atom in self.positive_only else anyl).extend(sorted(pairs))
                continue
            req = [(c, self.target(atom, {atom.a: c})) for c in free[atom.a]]
            (full if atom in self.positive_only else anyl).extend(req)
        return full, anyl

    def work(self, used, steps: Sequence[Mapping[str, int]]) -> Work:
        """What to do about an optimistic plan: labels it assumed, cells to split.

        ``used`` are the open literals the plan relies on (``planner.smt.Use``). A missing
        label is computed first (it may decide the literal without a split; the hull test
        alone for an atom that occurs only positively, whose literal only FULL makes true);
        a hull-only label is completed and its cell split in the same round (an OCCLUDED
        label passes to the children; a PARTIAL one leaves them open); other cells are split.
        Cells on the path that are not free for the robot, and cells two robots share in one
        state, are split too.
        """
        lat, maxd, out = self.lattice, self.lattice.max_depth, Work()
        for u in used:
            cells = dict(u.cells)
            if u.atom.pred == "visible":
                c, target = cells[u.atom.a], self.target(u.atom, cells)
                if self.is_pair(u.atom):
                    c2 = cells[u.atom.b]
                    if (c, c2) not in self.pairs[u.atom] or self.store.get(c, c2) is None:
                        self.pairs[u.atom].add((c, c2))
                        hull = u.atom in self.positive_only
                        (out.hull if hull else out.label).append((c, c2))
                        continue
                elif self.store.get(c, target) is None:  # hull test alone first if it may
                    (out.hull if u.atom in self.positive_only else out.label).append((c, target))
                    continue
                elif self.store.is_deferred(c, target):
                    if not self.splittable(c):
                        continue  # not FULL at max depth: final, nothing to learn
                    out.complete.append((c, target))  # OCCLUDED would pass to the children
            out.split |= {c for c in cells.values() if lat.depth(c) < maxd}
        if (out.label or out.hull) and self.pairs:
            self._path_pairs(steps, out)  # lazy robot-robot labels: the whole path
        for step in steps:
            for r, c in step.items():
                if not lat.is_free(c, self.radius[r]):
                    out.split.add(c)
        for k in range(1, len(steps)):
            shared = [steps[k][r] for r in self.robots]
            out.split |= {c for c in shared if shared.count(c) > 1 and lat.depth(c) < maxd}
            for i, a in enumerate(self.robots):
                c = steps[k][a]
                if lat.depth(c) < maxd and any(c == steps[k - 1][b] for b in self.robots[i + 1 :]):
                    out.split.add(c)
        out.split = {c for c in out.split if lat.is_leaf(c) and lat.depth(c) < maxd}
        return out

    def _path_pairs(self, steps: Sequence[Mapping[str, int]], out: Work) -> None:
        """Request the unlabelled free cell pairs of robot-robot atoms in every state of a
        path (hull test only for atoms that occur only positively).
        """
        n = len(self.robots)
        states = [(k, j) for k in range(len(steps)) for j in range(n if k + 1 < len(steps) else 1)]
        for atom, known in self.pairs.items():
            dest = out.hull if atom in self.positive_only else out.label
            for state in states:
                pos = state_positions(steps, self.robots, state)
                pr = (pos[atom.a], pos[atom.b])
                free = all(self.lattice.is_free(pos[r], self.radius[r]) for r in (atom.a, atom.b))
                if free and pr not in known:
                    known.add(pr)
                    dest.append(pr)


def _closure(problem: Problem, robot: str) -> set[int]:
    """Every allowed cell the robot can reach, at any number of steps."""
    allowed = set(problem.cells[robot])
    seen = {s for s in problem.starts(robot) if s in allowed}
    todo = list(seen)
    while todo:
        for n in problem.neighbors(todo.pop()):
            if n in allowed and n not in seen:
                seen.add(n)
                todo.append(n)
    return seen


def positive_only(formula: Formula) -> frozenset[Atom]:
    """Atoms that occur in the NNF ``formula`` only as positive literals."""
    negative: set[Atom] = set()
    stack = [formula]
    while stack:
        node = stack.pop()
        if isinstance(node, Not) and isinstance(node.arg, Atom):
            negative.add(node.arg)
            continue
        stack.extend(node.children())
    return frozenset(formula_atoms(formula) - negative)
