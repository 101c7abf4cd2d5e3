"""Abstraction refinement from the root (paper Fig. 1, Algorithm 3, §4.4-4.5).

The lattice starts at ``[planner] base_depth`` (default 0: the root alone, the paper's
"lattice maximum"); MIXED cells stay whole until a plan needs them. Each round:

1. **Optimistic solve** over the leaves: every undetermined literal that refinement could still
   make true is *open* (either value), cells that are mixed and above max depth are passable,
   and robots may share a cell unless it is at max depth. The shortest such plan has K steps.
   No optimistic plan of <= H steps (H = ``spec.horizon``, or ``HORIZON_CAP`` when the scene
   gives none) proves ``infeasible``: no plan exists on any lattice whose cells have depth
   <= max_depth, within H steps. When the literals that no reachable cell supports make the
   formula false, that holds for any number of steps.
2. **Pessimistic solve** on the same leaves with horizons K..K+wide (wide: slack, plus slack
   per earlier round in a row with this K, up to ``WIDEST``: coarse cells keep K short while a
   real plan needs longer paths into small cells): undetermined literals are false, every cell
   free for the robot, robots never share a cell after step 0, the one-robot-at-a-time rule
   holds. A plan found is a real plan; it is validated and returned.
3. **Refinement** where the *guide* needs it (of the optimistic plans of K..K+wide steps, one
   assuming fewest undetermined literals): labels it assumed are computed (missing: the hull
   test first if only FULL matters; hull-tested: completed); the cells of its other open
   literals, mixed cells on its path and cells two robots share are split (Alg. 3, l. 1). Labels,
   adjacency and the lattice carry over; FULL / OCCLUDED labels pass to children (Prop. 2).

Cells. The problems' cells are the current leaves *and* every split cell that is free for
the robot: a plan through a coarse free cell is a plan on a coarser lattice, and splitting the
cell for a label must not lose it (coarse cells make plans shorter in steps). Two cells are
neighbours when their interiors are disjoint and they share a face of positive area; robots are
kept out of overlapping cells (a split cell and the cells inside it).

Why the optimistic problem relaxes every lattice (argued rule by rule in docs/refinement.md).
Take any plan of K <= H steps on any lattice of the octree with cells of depth <= max_depth and
map each cell to itself when it is one of the problem's cells, else to the current leaf that
contains it. The image is a plan of the optimistic problem: it starts in a cell holding the
start; a free refined cell lies in a leaf that is free or mixed above max depth; consecutive
cells stay equal or neighbours (eq. 7); robots in distinct cells share an image only when it is
a leaf above max depth, where sharing is allowed; a literal true on the refined plan is true
on a decided image (Proposition 2: children inherit FULL and OCCLUDED, sub-boxes inherit
containment) and open on an undetermined one (``planner.refine.abstraction``: at max depth and
on split cells undetermined is final, except UNKNOWN in the *relaxed* problem); the rules
between steps are monotone in literal truth; the image has the same K steps.

So the optimistic shortest length K never decreases over rounds and bounds every plan from
below. The loop ends: every round computes a label, splits a leaf or returns, and there are
finitely many of each below max_depth; if the guide (K' <= K+wide steps) needed none of
these it would itself be a pessimistic plan of K' steps, which step 2 (the same K..K+wide)
would have found. The cells holding a start are split down to free ones first: every plan
passes through them.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from planner import smt
from planner.lattice import LabelStore, Lattice
from planner.ltl import Const, nnf, parse, to_text
from planner.ltl.nnf import assume_false
from planner.plan import PlanResult, PlanStats, PlanStatus
from planner.refine.abstraction import Abstraction, Work
from planner.refine.certificate import UnverifiedLabels, found_result
from planner.scene import Scene
from planner.smt.problem import OutcomeStatus, Problem
from planner.visibility import Status
from planner.world import World

EAGER_PAIRS = 256  # robot-robot pairs labelled up front while an atom has at most this many
LABEL_CHUNK = {"fast": 64, "paper": 8}  # labels computed between two time-limit checks
WIDEST = 16  # guides and the pessimistic solve look at most this far beyond K (or slack)


@dataclass(frozen=True, slots=True, kw_only=True)
class Ingredients:
    """Switches for the ablation of ``parkrangers bench`` (defaults: the fast pipeline).

    Attributes:
        hull_first: atoms that occur only positively get the hull test alone first, the full
            label only when an optimistic plan relies on it (fast method only).
        lazy_mixed: MIXED cells stay whole until a plan passes through one; False splits
            them eagerly down to max_depth when the lattice is built.
        fewest_open: each optimistic plan assumes as few undetermined one-robot literals as
            a shortest plan can (``linear`` encoding), so refinement goes where a plan is
            closest to real; False takes the solver's first plan.
        prune: the optimistic problem drops moves across sealed faces and treats a positive
            region literal as final where no sub-cell can be FULL (docs/refinement.md);
            False keeps both open until max depth.
        slack: the pessimistic solve tries K..K+slack steps (K: the optimistic length).
        widen: ... and slack more per earlier round in a row with this K (<= ``WIDEST``).
        sat_solver: the ``linear`` encoding is solved by CaDiCaL (PySAT); False: by Z3.
        guide_longer: with ``fewest_open``, the guide may be as long as the pessimistic range
            (module docstring) when it assumes fewer literals.
    """

    hull_first: bool = True
    lazy_mixed: bool = True
    fewest_open: bool = True
    prune: bool = True
    slack: int = 2
    sat_solver: bool = True
    guide_longer: bool = True
    widen: bool = True


class _OutOfTime(Exception): ...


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
        *,
        workers: int,
        time_limit_s: float,
        progress: Callable[[str], None] | None,
        ingredients: Ingredients,
        reuse: tuple[World, Lattice, LabelStore] | None = None,
    ) -> None:
        self.t0 = time.perf_counter()
        self.scene, self.method, self.encoding = scene, method, encoding
        self.deadline = self.t0 + time_limit_s
        self.progress: Callable[[str], None] = progress or (lambda msg: None)
        ing = ingredients
        self.slack, self.fewest_open = ing.slack, ing.fewest_open
        self.widen, self.same_k = ing.widen, 0  # same_k: rounds in a row that found this K
        self.solver = "sat" if ing.sat_solver else "z3"
        self.guide_longer = ing.guide_longer
        self.fixed_n = scene.planner.fixed_horizon
        self.H = scene.spec.horizon_bound
        opts = scene.planner
        base = min(opts.base_depth, opts.max_depth)
        ta = time.perf_counter()
        if reuse is not None:  # planner.replan: the lattice and labels of an earlier plan
            self.world, self.lattice, self.store = reuse
        else:
            self.world = World(scene)
            self.lattice = Lattice(
                self.world,
                radii=sorted({float(r.radius) for r in scene.robots}),
                base_depth=base,
                max_depth=opts.max_depth,
                mixed_depth=base if ing.lazy_mixed else opts.max_depth,
            )
            self.store = LabelStore(self.lattice, method=method, workers=workers)
        self.build_s = time.perf_counter() - ta
        self.formula_text = to_text(parse(scene.spec.formula))
        formula = nnf(parse(scene.spec.formula, file=scene.path, field="spec.formula"))
        self.ab = Abstraction(
            scene,
            self.lattice,
            self.store,
            formula=formula,
            hull_first=ing.hull_first and method == "fast",
            prune=ing.prune,
        )
        self.stats = _Stats()
        self.demoted_full = False  # a FULL label was demoted (planner.lattice.store.demote)

    # -- helpers --------------------------------------------------------------------------
    def left(self) -> float:
        return self.deadline - time.perf_counter()

    def label(self, req: list, *, need: str = "any") -> None:
        """Compute labels in chunks, checking the time limit in between."""
        step = LABEL_CHUNK[self.method] * (16 if need == "full" else 1)
        for i in range(0, len(req), step):
            if self.left() <= 0:
                raise _OutOfTime
            self.store.ensure(req[i : i + step], need=need)

    def smt(self, problem: Problem, optimistic: bool, guide_slack: int = 0) -> smt.Outcome:
        t = time.perf_counter()
        out = smt.solve(
            problem,
            encoding=self.encoding,
            optimistic=optimistic,
            time_limit_s=max(self.left(), 0.001),
            fewest_open=self.fewest_open,
            solver=self.solver,
            guide_slack=guide_slack,
        )
        self.stats.planning_s += time.perf_counter() - t
        if not optimistic:
            self.stats.nodes_in_smt = out.cells_in_smt
        return out

    # -- the loop -------------------------------------------------------------------------
    def run(self) -> PlanResult:
        try:
            return self._run()
        except _OutOfTime:
            return self.result(PlanStatus.BUDGET_EXHAUSTED, "time limit (labelling)")

    def _run(self) -> PlanResult:
        ab, H = self.ab, self.H
        h_lo = H if self.fixed_n else 1  # no plan is shorter (optimistic lower bound)
        self.stats.refinements += ab.free_starts()
        while True:
            self.stats.rounds += 1
            before = (self.learned(), self.store.computed, self.lattice.leaf_count)
            if self.left() <= 0:
                return self.result(PlanStatus.BUDGET_EXHAUSTED, "time limit")
            opt = ab.problem(horizon=H, min_horizon=h_lo, optimistic=True)
            if opt is None:
                return self.result(
                    PlanStatus.INFEASIBLE, "a start cell is not free at max depth", any_horizon=True
                )
            wide = self.reach()  # guides and the pessimistic solve: K..K+wide steps
            first = (H if self.fixed_n else min(H, h_lo + wide), h_lo)
            pess = self.ensure_labels(*first)
            if assume_false(opt.formula, ab.impossible(opt)) == Const(False):
                return self.result(
                    PlanStatus.INFEASIBLE,
                    "no reachable cell can satisfy the formula",
                    any_horizon=True,
                )
            out = self.smt(opt, True, guide_slack=wide if self.guide_longer else 0)
            if out.status is OutcomeStatus.UNKNOWN:
                return self.result(PlanStatus.BUDGET_EXHAUSTED, "time limit (SMT)")
            if out.status is OutcomeStatus.INFEASIBLE:
                return self._no_optimistic_plan(h_lo)
            K = out.horizon_tried  # the shortest length; out.steps may be a longer guide
            self.same_k = self.same_k + 1 if h_lo == K else 1
            h_lo = K
            hp = H if self.fixed_n else min(H, K + wide)
            if (hp, h_lo) != first:  # the optimistic plan is longer than the last one
                pess = self.ensure_labels(hp, h_lo)
            if pess is not None:
                res = self.smt(pess, False)
                self._log(before, K, res.status)
                if res.status is OutcomeStatus.FOUND:
                    plan = self.found(res.steps)
                    if plan is not None:
                        return plan
                if res.status is OutcomeStatus.UNKNOWN:
                    return self.result(PlanStatus.BUDGET_EXHAUSTED, "time limit (SMT)")
            work = ab.work(out.used, out.steps)
            if not work and self.learned() == before[0]:
                # nothing learned this round: cannot happen (solve.py docstring), never loop
                return self.result(PlanStatus.BUDGET_EXHAUSTED, "no refinement possible")
            self.apply(work)

    def reach(self) -> int:
        """Steps beyond K the round's guides and pessimistic solve try (docstring, step 2)."""
        wide = min(self.slack * (1 + self.same_k), max(self.slack, WIDEST))
        return wide if self.widen else self.slack

    def learned(self) -> int:
        """Labels computed or inherited, plus robot-robot pairs the problems list (a replan
        lists pairs already labelled): the loop's progress besides splits.
        """
        listed = sum(len(p) for p in self.ab.pairs.values())
        return self.store.computed + self.store.inherited + listed

    def ensure_labels(self, horizon: int, shortest: int) -> Problem | None:
        """Label what the pessimistic problem of ``shortest..horizon`` steps reads; return it."""
        pess = self.ab.problem(horizon=horizon, min_horizon=shortest, optimistic=False)
        if pess is not None:
            full, anyl = self.ab.label_requests(pess, EAGER_PAIRS)
            self.label(full, need="full")
            self.label(anyl)
        return pess

    def _no_optimistic_plan(self, h_lo: int) -> PlanResult:
        """Optimistic infeasible: infeasible, unless only UNKNOWN labels at max depth block."""
        relaxed = self.ab.problem(horizon=self.H, min_horizon=h_lo, optimistic=True, relaxed=True)
        if relaxed is not None and self.smt(relaxed, True).status is OutcomeStatus.INFEASIBLE:
            return self.result(PlanStatus.INFEASIBLE, "no plan at any depth <= max_depth")
        return self.result(
            PlanStatus.BUDGET_EXHAUSTED, "labels still UNKNOWN at max_depth block every plan"
        )

    def apply(self, work: Work) -> None:
        self.label(work.hull, need="full")
        self.label(work.label)
        self.label(work.complete)
        for c in sorted(work.split):
            if self.lattice.is_leaf(c):
                self.store.refine(c)
                self.stats.refinements += 1

    def _log(self, before: tuple[int, int, int], K: int, status: str) -> None:
        """One progress line per round: cells at its start, new labels computed in it."""
        self.progress(
            f"round {self.stats.rounds}: cells {before[2]}, optimistic {K} steps, "
            f"labels {len(self.store)} (+{self.store.computed - before[1]}), {status}"
        )

    # -- results --------------------------------------------------------------------------
    def plan_stats(self) -> PlanStats:
        st, rounds = self.store, max(self.stats.rounds, 1)
        return PlanStats(
            method=self.method,
            encoding=self.encoding,
            nodes_processed=self.lattice.nodes_processed,
            nodes_in_smt=self.stats.nodes_in_smt,
            refinements=self.stats.refinements,
            label_tests=st.label_tests,
            abstraction_s=round(self.build_s + st.label_time_s, 4),
            planning_s=round(self.stats.planning_s, 4),
            total_s=round(time.perf_counter() - self.t0, 4),
            rounds=self.stats.rounds,
            labels=len(st),
            labels_computed=st.computed,
            labels_inherited=st.inherited + st.carried,
            labels_computed_per_round=round(st.computed / rounds, 1),
        )

    def result(self, status: PlanStatus, reason: str, *, any_horizon: bool = False) -> PlanResult:
        """A result without a plan; ``bounds`` say what it covers (``any_horizon``: proved
        for plans of any length, else for at most H steps).
        """
        if status is PlanStatus.INFEASIBLE and self.demoted_full:  # that FULL may be needed
            status = PlanStatus.BUDGET_EXHAUSTED
            reason += " (after setting aside a FULL label)"
        h = None if any_horizon else self.H
        bound = f"{h} steps" if h is not None else "any number of steps"
        return PlanResult(
            status=status,
            scene=self.scene.name,
            formula=self.formula_text,
            robots=self.ab.robots,
            horizon=self.H,
            stats=self.plan_stats(),
            reason=f"{reason}; bounds: max_depth {self.lattice.max_depth}, {bound}",
            bounds={"max_depth": self.lattice.max_depth, "horizon": h},  # type: ignore[dict-item]
        )

    def found(self, steps: list[dict[str, int]]) -> PlanResult | None:
        """The validated plan; None when it relies on labels that ``check`` cannot re-prove
        (true labels beyond the re-proof's budget): they are demoted to UNKNOWN and planning
        goes on. A demoted FULL was final at max depth, so no "infeasible" is claimed after it.
        """
        try:
            return found_result(
                self.ab,
                self.scene,
                steps,
                formula=self.formula_text,
                stats=self.plan_stats(),
                world=self.world,
            )
        except UnverifiedLabels as exc:
            for cid, target, status in exc.labels:
                self.store.demote(cid, target)
                self.demoted_full |= status is Status.FULL
            self.progress(f"{len(exc.labels)} label(s) the checker cannot re-prove set aside")
            return None


def solve_scene(
    scene: Scene,
    *,
    method: str | None = None,
    encoding: str | None = None,
    workers: int | None = None,
    time_limit_s: float | None = None,
    progress: Callable[[str], None] | None = None,
    ingredients: Ingredients | None = None,
) -> PlanResult:
    """Plan for a scene: abstraction from the root, SMT planning, refinement; validated.

    Args:
        scene: the loaded scene.
        method: visibility tests, ``fast`` or ``paper`` (default: the scene's).
        encoding: ``linear`` or ``paper`` (default: the scene's).
        workers: labelling processes (0 = one per core; default: the scene's).
        time_limit_s: wall-clock budget (default: the scene's ``time_limit_s``).
        progress: called with one line per round (round, cells, labels, status).
        ingredients: ablation switches (default: :class:`Ingredients`).

    Returns:
        PlanResult with status ``found`` (validated by planner.validate), ``infeasible``
        (``bounds`` says within which depth and horizon) or ``budget_exhausted``.
    """
    opts = scene.planner
    p = _Planner(
        scene,
        method or opts.method,
        encoding or opts.encoding,
        workers=opts.workers if workers is None else workers,
        time_limit_s=opts.time_limit_s if time_limit_s is None else time_limit_s,
        progress=progress,
        ingredients=ingredients or Ingredients(),
    )
    try:
        return p.run()
    finally:
        p.store.close()
