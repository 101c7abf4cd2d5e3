"""Abstraction refinement driven by planning (paper Fig. 1, Algorithm 3, §4.4-4.5).

Each round: label the cells the robots can reach within the horizon against the formula's
targets; solve pessimistically (undetermined labels satisfy no literal). Found: validate and
return. The horizon starts at 1 and grows by one per round while no plan exists, so cells
farther away are labelled only when shorter plans fail (the plan found is a shortest one on
the lattice). At the scene's horizon, solve optimistically: undetermined values that refinement could still
decide take either value, and cells that are not free but not blocked and not at max depth are
passable. That problem is a relaxation of every refinement of the lattice (a refined plan maps
to its parent cells: children of adjacent cells are adjacent or equal, a child's FULL/OCCLUDED
label means the parent is the same or undetermined), so *no optimistic plan proves that no plan
exists at any depth <= max_depth* within the horizon. An optimistic plan names the literals it
assumed; their cells are refined (both cells of a robot-robot pair, and mixed cells on its path)
or their missing robot-robot labels are computed, and the loop repeats. Every round refines or
labels something, so the loop ends: ``found``, ``infeasible`` or ``budget_exhausted`` (time,
or labels still UNKNOWN at max depth that a better test might decide).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from planner import smt
from planner.core.geometry import Box
from planner.lattice import LabelStore, Lattice
from planner.lattice.store import DEFERRED
from planner.ltl import Atom, Not, nnf, parse, to_text
from planner.ltl.ast import atoms as formula_atoms
from planner.plan import PlanResult, certificate_entry, make_waypoints
from planner.scene import Scene
from planner.smt.problem import Problem, reach_distances, state_positions
from planner.validate import validate_plan
from planner.visibility import Label, Status
from planner.world import World

EAGER_PAIRS = 256  # robot-robot pairs labelled up front when there are at most this many;
# beyond, pairs are labelled lazily: those an optimistic plan relies on (3D pairs cost ~0.1 s)


LABEL_CHUNK = {"fast": 64, "paper": 8}  # labels computed between two time-limit checks


class _OutOfTime(Exception):
    pass


@dataclass
class _Stats:
    refinements: int = 0
    planning_s: float = 0.0
    rounds: int = 0
    nodes_in_smt: int = 0


class _Planner:
    def __init__(
        self,
        scene: Scene,
        method: str,
        encoding: str,
        workers: int,
        time_limit_s: float,
        progress: Callable[[str], None] | None,
    ) -> None:
        self.t0 = time.perf_counter()
        self.scene = scene
        self.method, self.encoding = method, encoding
        self.deadline = self.t0 + time_limit_s
        self.progress = progress or (lambda msg: None)
        self.robots = tuple(r.name for r in scene.robots)
        self.radius = {r.name: float(r.radius) for r in scene.robots}
        self.start = {r.name: r.start for r in scene.robots}
        self.regions = {g.name: g.box for g in scene.regions}
        self.formula_text = scene.spec.formula
        self.formula = nnf(parse(scene.spec.formula, file=scene.path, field="spec.formula"))
        self.atoms = sorted(formula_atoms(self.formula), key=str)
        self.horizon = scene.spec.horizon
        self.h = 1  # current horizon: grown to the scene's before any refinement
        self.min_h = 1  # shorter plans are known to fail on the current lattice
        ta = time.perf_counter()
        self.world = World(scene)
        self.lattice = Lattice(
            self.world,
            radii=sorted(set(self.radius.values())),
            base_depth=min(scene.planner.base_depth, scene.planner.max_depth),
            max_depth=scene.planner.max_depth,
            # MIXED cells stay whole until an optimistic plan passes through one (lazy, §4.4)
            mixed_depth=min(scene.planner.base_depth, scene.planner.max_depth),
        )
        self.build_s = time.perf_counter() - ta
        self.store = LabelStore(self.lattice, method=method, workers=workers)
        self.pairs: dict[Atom, set[tuple[int, int]]] = {
            a: set() for a in self.atoms if self._is_pair(a)
        }
        # Atoms with only positive literals in the NNF need only "FULL or not" to plan
        # pessimistically: their labels start as the hull test alone (LabelStore need="full")
        # and are completed only when an optimistic plan relies on one.
        # The paper-faithful method computes every label in full, as the paper does.
        self.positive_only = _positive_only(self.formula) if method == "fast" else frozenset()
        self.stats = _Stats()

    # -- atoms ----------------------------------------------------------------------------
    def _is_pair(self, atom: Atom) -> bool:
        return atom.pred == "visible" and atom.b in self.robots and atom.b != atom.a

    def _target(self, atom: Atom, cells) -> Box | int:
        if atom.b in self.regions:
            return self.regions[atom.b]
        return cells[atom.b] if atom.b != atom.a else cells[atom.a]

    def value(self, atom: Atom, cells) -> bool | None:
        c = cells[atom.a]
        if atom.pred == "in":
            box, region = self.lattice.box(c), self.regions[atom.b]
            if region.contains_box(box):
                return True
            return False if not box.intersects(region) else None
        label = self.store.get(c, self._target(atom, cells))
        if label is None:
            return None
        return (
            True
            if label.status is Status.FULL
            else False
            if label.status is Status.OCCLUDED
            else None
        )

    def fixed(self, relaxed: bool):
        """Undetermined values refinement cannot change (optimistic problems)."""
        maxd = self.lattice.max_depth

        def fixed(atom: Atom, cells) -> bool:
            ids = [cells[r] for r in ((atom.a, atom.b) if self._is_pair(atom) else (atom.a,))]
            if any(self.lattice.depth(c) < maxd for c in ids):
                return False
            if atom.pred == "in":
                return True
            label = self.store.get(ids[0], self._target(atom, cells))
            if label is None or label.proof == DEFERRED:
                return False
            return not (relaxed and label.status is Status.UNKNOWN)

        return fixed

    def pair_values(self, atom: Atom) -> dict[tuple[int, int], bool | None]:
        out = {}
        for c1, c2 in self.pairs[atom]:
            if self.lattice.is_leaf(c1) and self.lattice.is_leaf(c2):
                out[(c1, c2)] = self.value(atom, {atom.a: c1, atom.b: c2})
        return out

    # -- rounds ---------------------------------------------------------------------------
    def problem(self, *, optimistic: bool, relaxed: bool = False) -> Problem | None:
        lat, maxd = self.lattice, self.lattice.max_depth
        leaves = lat.leaves()
        cells, starts = {}, {}
        for r in self.robots:
            ok = [
                c
                for c in leaves
                if lat.is_free(c, self.radius[r])
                or (optimistic and lat.depth(c) < maxd and not lat.is_blocked(c))
            ]
            okset = set(ok)
            st = tuple(c for c in lat.leaves_meeting(Box.point(self.start[r])) if c in okset)
            if not st:
                return None
            cells[r], starts[r] = ok, st
        allowed = {c for r in self.robots for c in cells[r]}
        return Problem(
            robots=self.robots,
            horizon=self.h,
            min_horizon=1 if optimistic else self.min_h,
            formula=self.formula,
            start=starts,
            cells=cells,
            neighbors=lambda c: [n for n in lat.neighbors(c) if n in allowed],
            atom_value=self.value,
            pair_values=self.pair_values,
            fixed=self.fixed(relaxed) if optimistic else None,
        )

    def ensure_labels(self, problem: Problem) -> None:
        reach = {r: reach_distances(problem, r) for r in self.robots}
        free = {
            r: [c for c in reach[r] if self.lattice.is_free(c, self.radius[r])] for r in self.robots
        }
        req: list[tuple[int, Box | int]] = []
        req_full: list[tuple[int, Box | int]] = []
        for atom in self.atoms:
            if atom.pred != "visible":
                continue
            if self._is_pair(atom):
                n = len(free[atom.a]) * len(free[atom.b])
                if n <= EAGER_PAIRS:
                    pairs = {(c1, c2) for c1 in free[atom.a] for c2 in free[atom.b]}
                    self.pairs[atom] |= pairs
                    req += [(c1, c2) for c1, c2 in pairs]
            else:
                target = self._target(atom, {atom.a: 0})
                pairs = [(c, target if isinstance(target, Box) else c) for c in free[atom.a]]
                (req_full if atom in self.positive_only else req).extend(pairs)
        self.label(req_full, need="full")
        self.label(req)

    def label(self, req: list[tuple[int, Box | int]], *, need: str = "any") -> None:
        """Compute labels in chunks, checking the time limit in between."""
        step = LABEL_CHUNK[self.method] * (16 if need == "full" else 1)
        for i in range(0, len(req), step):
            if self.left() <= 0:
                raise _OutOfTime
            self.store.ensure(req[i : i + step], need=need)

    def left(self) -> float:
        return self.deadline - time.perf_counter()

    def smt(self, problem: Problem, optimistic: bool) -> smt.Outcome:
        t = time.perf_counter()
        out = smt.solve(
            problem,
            encoding=self.encoding,
            optimistic=optimistic,
            time_limit_s=max(self.left(), 0.001),
        )
        self.stats.planning_s += time.perf_counter() - t
        if not optimistic:
            self.stats.nodes_in_smt = out.cells_in_smt
        return out

    def run(self) -> PlanResult:
        try:
            return self._run()
        except _OutOfTime:
            return self.result("budget_exhausted", reason="time limit (labelling)")

    def _run(self) -> PlanResult:
        while True:
            self.stats.rounds += 1
            rnd = self.stats.rounds
            if self.left() <= 0:
                return self.result("budget_exhausted", reason="time limit")
            pess = self.problem(optimistic=False)
            opt = self.problem(optimistic=True)
            if opt is None:
                return self.result("infeasible", reason="a start cell is not free at max depth")
            self.ensure_labels(opt)
            if pess is not None:
                out = self.smt(pess, False)
                self._say(rnd, out.status)
                if out.status == "found":
                    return self.found(pess, out.steps)
                if out.status == "unknown":
                    return self.result("budget_exhausted", reason="time limit (SMT)")
            if self.h < self.horizon:  # longer plans on this lattice before any refinement
                self.h += 1
                self.min_h = self.h
                continue
            self.min_h = 1
            out = self.smt(opt, True)
            self._say(rnd, f"optimistic {out.status}")
            if out.status == "unknown":
                return self.result("budget_exhausted", reason="time limit (SMT)")
            if out.status == "infeasible":
                relaxed = self.smt(self.problem(optimistic=True, relaxed=True), True)
                if relaxed.status == "infeasible":
                    return self.result("infeasible", reason="no plan at any depth <= max_depth")
                return self.result(
                    "budget_exhausted", reason="labels still UNKNOWN at max_depth block every plan"
                )
            if not self.refine(opt, out):
                return self.result("budget_exhausted", reason="no refinement possible")

    def refine(self, problem: Problem, out: smt.Outcome) -> bool:
        lat, maxd = self.lattice, self.lattice.max_depth
        split: set[int] = set()
        label: list[tuple[int, Box | int]] = []
        complete: list[tuple[int, Box | int]] = []
        for u in out.used:
            cells = dict(u.cells)
            if u.atom.pred == "visible" and not self._is_pair(u.atom):
                c, target = cells[u.atom.a], self._target(u.atom, cells)
                if self.store.is_deferred(c, target):
                    complete.append((c, target))  # learn the real label before splitting
                    continue
            if self._is_pair(u.atom):
                c1, c2 = cells[u.atom.a], cells[u.atom.b]
                if (c1, c2) not in self.pairs[u.atom] or self.store.get(c1, c2) is None:
                    self.pairs[u.atom].add((c1, c2))
                    label.append((c1, c2))
                    continue
            split |= {c for c in cells.values() if lat.depth(c) < maxd}
        for step in out.steps:
            for r, c in step.items():
                if not lat.is_free(c, self.radius[r]):
                    split.add(c)
        if label:  # lazy robot-robot labels: the whole candidate path at once
            for atom in self.pairs:
                for k in range(len(out.steps)):
                    for j in range(len(self.robots)):
                        if k + 1 == len(out.steps) and j:
                            break
                        pos = state_positions(out.steps, self.robots, (k, j))
                        pr = (pos[atom.a], pos[atom.b])
                        if (
                            all(
                                lat.is_free(c, self.radius[r]) for c, r in zip(pr, (atom.a, atom.b))
                            )
                            and pr not in self.pairs[atom]
                        ):
                            self.pairs[atom].add(pr)
                            label.append(pr)
            self.label(label)
        if complete:
            self.label(complete)
            return True
        for c in sorted(split):
            if lat.is_leaf(c) and lat.depth(c) < maxd:
                self.store.refine(c)
                self.stats.refinements += 1
        return bool(label or split)

    def _say(self, rnd: int, status: str) -> None:
        self.progress(
            f"round {rnd}: horizon {self.h}, cells {self.lattice.leaf_count}, "
            f"labels {len(self.store)}, status {status}"
        )

    # -- results --------------------------------------------------------------------------
    def stats_dict(self) -> dict:
        total = time.perf_counter() - self.t0
        return {
            "method": self.method,
            "encoding": self.encoding,
            "nodes_processed": self.lattice.nodes_processed,
            "nodes_in_smt": self.stats.nodes_in_smt,
            "refinements": self.stats.refinements,
            "label_tests": self.store.label_tests,
            "abstraction_s": round(self.build_s + self.store.label_time_s, 4),
            "planning_s": round(self.stats.planning_s, 4),
            "total_s": round(total, 4),
            "rounds": self.stats.rounds,
            "labels": len(self.store),
        }

    def result(self, status: str, *, reason: str = "") -> PlanResult:
        return PlanResult(
            status=status,
            scene=self.scene.name,
            formula=to_text(parse(self.formula_text)),
            robots=self.robots,
            horizon=self.horizon,
            stats=self.stats_dict(),
            reason=reason,
        )

    def found(self, problem: Problem, steps: list[dict[str, int]]) -> PlanResult:
        lat = self.lattice
        K = len(steps) - 1
        cells = tuple({r: lat.box(step[r]) for r in self.robots} for step in steps)
        waypoints = {
            r: tuple(make_waypoints([c[r] for c in cells], self.start[r])) for r in self.robots
        }
        cert = []
        states = [(k, 0) for k in range(K + 1)]
        states += [(k, j) for k in range(K) for j in range(1, len(self.robots))]
        for k, j in sorted(states):
            pos = state_positions(steps, self.robots, (k, j))
            for atom in self.atoms:
                if atom.pred != "visible" or (j and not self._is_pair(atom)):
                    continue
                target = self._target(atom, pos)
                if self._is_pair(atom):
                    if (pos[atom.a], pos[atom.b]) not in self.pairs[atom]:
                        continue
                    if j and all(steps[k][r] == pos[r] for r in (atom.a, atom.b)):
                        continue  # not a mixed state for this pair
                    if j and all(steps[k + 1][r] == pos[r] for r in (atom.a, atom.b)):
                        continue
                lab: Label | None = self.store.get(pos[atom.a], target)
                if lab is None or lab.status is Status.UNKNOWN:
                    continue
                tbox = target if isinstance(target, Box) else lat.box(target)
                cert.append(
                    certificate_entry(
                        step=k,
                        moved=j,
                        robot=atom.a,
                        cell=lat.box(pos[atom.a]),
                        target=atom.b,
                        target_box=tbox,
                        label_json=lab.to_json(),
                    )
                )
        plan = PlanResult(
            status="found",
            scene=self.scene.name,
            formula=to_text(parse(self.formula_text)),
            robots=self.robots,
            horizon=K,
            cells=cells,
            waypoints=waypoints,
            certificate=tuple(cert),
            stats=self.stats_dict(),
        )
        reasons = validate_plan(self.scene, plan.to_json(), world=self.world)
        if reasons:
            raise AssertionError(
                "planner produced a plan that fails validation: " + "; ".join(reasons)
            )
        return plan


def solve_scene(
    scene: Scene,
    *,
    method: str | None = None,
    encoding: str | None = None,
    workers: int | None = None,
    time_limit_s: float | None = None,
    progress: Callable[[str], None] | None = None,
) -> PlanResult:
    """Plan for a scene: abstraction, SMT planning, refinement; the plan is validated.

    Args:
        scene: the loaded scene.
        method: visibility tests, ``fast`` or ``paper`` (default: the scene's).
        encoding: ``linear`` or ``paper`` (default: the scene's).
        workers: labelling processes (0 = one per core; default: the scene's).
        time_limit_s: wall-clock budget (default: the scene's ``time_limit_s``).
        progress: called with one line per round (round, cells, labels, status).

    Returns:
        PlanResult with status ``found`` (validated by planner.validate), ``infeasible`` or
        ``budget_exhausted``.
    """
    opts = scene.planner
    p = _Planner(
        scene,
        method or opts.method,
        encoding or opts.encoding,
        opts.workers if workers is None else workers,
        opts.time_limit_s if time_limit_s is None else time_limit_s,
        progress,
    )
    try:
        return p.run()
    finally:
        p.store.close()


def _positive_only(formula) -> frozenset[Atom]:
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
