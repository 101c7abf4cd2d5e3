"""The ``linear`` encoding: Boolean positions, one-step recurrences, one incremental solver.

Clauses over integer literals, solved by a back end of ``planner.smt.backends`` (CaDiCaL by
default, or Z3).

* Positions: one Bool per (robot, step, cell), created only when the cell's BFS distance from
  the start is <= step; exactly one per (robot, step) (a cardinality constraint).
* Mobility (eq. 7) both ways: a robot at cell i at step k+1 was at i or a neighbour at step k,
  and a robot at i at step k is at i or a neighbour at step k+1.
* Literals: one Bool per (NNF literal, state); a positive ``visible`` literal only from FULL
  cells (pairs), a negative one only from OCCLUDED ones (eq. 8 / 9, three-valued).
* Spec: one Bool per (subformula, step), implied by its one-step recurrence (NNF is monotone,
  so implication suffices; each implication is written as clauses), with ``end_k`` marking
  the last step:
  F ψ_k -> ψ_k | (!end_k & Fψ_{k+1}); G ψ_k -> ψ_k & (end_k | Gψ_{k+1});
  (φ U ψ)_k -> ψ_k | (φ_k & !end_k & U_{k+1}); (φ R ψ)_k -> ψ_k & (φ_k | end_k | R_{k+1});
  X ψ_k -> !end_k & ψ_{k+1}; WX ψ_k -> end_k | ψ_{k+1}.
* Horizons 1..H on one solver, assuming end_K and !end_j (j < K): the first plan is shortest.
* Fewest assumptions (optimistic): among the shortest plans, one assuming few undetermined
  one-robot literals; with ``guide_slack`` g, when that plan assumes more than
  ``GUIDE_FEW`` literals, horizons K+1..K+g are searched too, and a longer plan is returned
  when it assumes at least ``GUIDE_GAIN`` fewer than the best so far; ``horizon_tried`` stays K, the
  shortest length (the refinement loop's lower bound).
"""

from __future__ import annotations

import time
from collections import defaultdict

from planner.ltl.ast import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Formula,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
    subformulas,
)
from planner.smt.backends import Backend, backend
from planner.smt.plancheck import finish
from planner.smt.problem import (
    Literal,
    Outcome,
    OutcomeStatus,
    Problem,
    State,
    literal_truth,
    literals,
    reach_distances,
    state_source,
)
from planner.smt.values import Values

GUIDE_FEW = 2  # a shortest guide assuming at most this many literals is kept as it is
GUIDE_GAIN = 2  # a longer guide is taken when it assumes at least this many fewer literals


class _Late(Exception):  # the time limit passed while a layer was being encoded
    pass


class LinearEncoder:
    """Incremental encoder; ``solve`` tries horizons 1..H (``solver``: a back end name)."""

    def __init__(
        self,
        problem: Problem,
        *,
        optimistic: bool = False,
        fewest_open: bool = False,
        solver: str = "sat",
        guide_slack: int = 0,
    ) -> None:
        self.p = problem
        self.guide_slack = guide_slack
        self.optimistic = optimistic
        self.fewest_open = fewest_open
        self.n = len(problem.robots)
        self.dist = {r: reach_distances(problem, r) for r in problem.robots}
        self.vals = Values(problem, optimistic, self.dist)
        self.b: Backend = backend(solver)
        self.true = self.b.var()
        self.b.clause([self.true])
        self.at: dict[tuple[str, int, int], int] = {}
        self.layer: dict[tuple[str, int], list[int]] = {}
        self.lits = literals(problem.formula)
        self.lit_set = frozenset(self.lits)
        self.lit_vars: dict[tuple[Literal, State], int] = {}
        self.sub_vars: dict[tuple[Formula, int], int] = {}
        self.end: dict[int, int] = {}
        self.nodes = [
            g
            for g in subformulas(problem.formula)
            if not isinstance(g, Atom | Const) and not _is_neg_lit(g)
        ]
        self.forcing = problem.safe_between_steps and self.n > 1
        self._nbrs: dict[int, list[int]] = {}
        self.open_uses: list[int] = []  # one-robot literals that hold by assumption
        self.built = -1
        self.deadline = float("inf")  # set by solve; encoding a layer stops past it (_Late)

    # -- clauses --------------------------------------------------------------------------
    def clause(self, *lits: int) -> None:
        self.b.clause(lits)

    # -- variables ------------------------------------------------------------------------
    def nbrs(self, c: int) -> list[int]:
        if c not in self._nbrs:
            self._nbrs[c] = list(self.p.neighbors(c))
        return self._nbrs[c]

    def end_var(self, k: int) -> int:
        if k not in self.end:
            self.end[k] = self.b.var()
        return self.end[k]

    def lit_var(self, L: Literal, state: State) -> int:
        key = (L, state)
        if key not in self.lit_vars:
            self.lit_vars[key] = self.b.var()
        return self.lit_vars[key]

    def sub(self, g: Formula, k: int) -> int:
        if isinstance(g, Const):
            return self.true if g.value else -self.true
        if isinstance(g, Atom):
            return self.lit_var((g, True), (k, 0))
        if isinstance(g, Not) and isinstance(g.arg, Atom):
            return self.lit_var((g.arg, False), (k, 0))
        key = (g, k)
        if key not in self.sub_vars:
            self.sub_vars[key] = self.b.var()
        return self.sub_vars[key]

    # -- layers ---------------------------------------------------------------------------
    def add_layer(self, k: int) -> None:
        opens = len(self.open_uses)
        for r in self.p.robots:
            cells = sorted(c for c, d in self.dist[r].items() if d <= k)
            self.layer[(r, k)] = cells
            vs = [self._new_at(r, k, c) for c in cells]
            if not vs:
                self.clause(-self.true)
                continue
            self.clause(*vs)
            if len(vs) > 1:
                self.b.at_most_one(vs)
            if k > 0:
                for c in cells:
                    prev = [
                        self.at[(r, k - 1, j)]
                        for j in [c, *self.nbrs(c)]
                        if (r, k - 1, j) in self.at
                    ]
                    self.clause(-self.at[(r, k, c)], *prev)
                for c in self.layer[(r, k - 1)]:
                    nxt = [self.at[(r, k, j)] for j in [c, *self.nbrs(c)] if (r, k, j) in self.at]
                    self.clause(-self.at[(r, k - 1, c)], *nxt)
        if k > 0 and self.p.exclusive and self.n > 1:
            self._exclusive(k)
        for L in self.lits:
            if time.perf_counter() > self.deadline:
                raise _Late
            self._define_literal(L, (k, 0))
        if k > 0 and self.p.safe_between_steps and self.n > 1:
            self._dominance(k - 1)
        end_k = self.end_var(k)
        for g in self.nodes:
            self._define(g, k, end_k)
        if self.optimistic and self.fewest_open and len(self.open_uses) > opens:  # few assumed
            self.b.prefer_false(self.open_uses[opens:])
        self.built = k

    def _exclusive(self, k: int) -> None:
        """No shared cell at step k, nor between robot i at k and a later robot at k-1."""
        robots = self.p.robots
        for i, a in enumerate(robots):
            for b in robots[i + 1 :]:
                for c in self.layer[(a, k)]:
                    for d in self.p.clashes(c):
                        for kb in (k, k - 1):
                            if (b, kb, d) in self.at:
                                self.clause(-self.at[(a, k, c)], -self.at[(b, kb, d)])

    def _new_at(self, r: str, k: int, c: int) -> int:
        v = self.b.var()
        self.at[(r, k, c)] = v
        return v

    def _define(self, g: Formula, k: int, e: int) -> None:
        """Clauses of ``sub(g, k) -> recurrence of g`` (module docstring; ``e``: end_k)."""
        s, sub, cl = self.sub(g, k), self.sub, self.clause
        if isinstance(g, And):
            cl(-s, sub(g.left, k))
            cl(-s, sub(g.right, k))
        elif isinstance(g, Or):
            cl(-s, sub(g.left, k), sub(g.right, k))
        elif isinstance(g, Next):
            cl(-s, -e)
            cl(-s, sub(g.arg, k + 1))
        elif isinstance(g, WeakNext):
            cl(-s, e, sub(g.arg, k + 1))
        elif isinstance(g, Eventually):
            a = sub(g.arg, k)
            cl(-s, a, -e)
            cl(-s, a, sub(g, k + 1))
        elif isinstance(g, Always):
            cl(-s, sub(g.arg, k))
            cl(-s, e, sub(g, k + 1))
        elif isinstance(g, Until):
            b = sub(g.right, k)
            cl(-s, b, sub(g.left, k))
            cl(-s, b, -e)
            cl(-s, b, sub(g, k + 1))
        elif isinstance(g, Release):
            cl(-s, sub(g.right, k))
            cl(-s, sub(g.left, k), e, sub(g, k + 1))
        else:
            raise ValueError(f"not an NNF node: {g}")

    def _define_literal(self, L: Literal, state: State) -> None:
        """Constraints tying a literal's variable to the positions (eq. 8 / 9)."""
        atom, positive = L
        k, j = state
        v = self.lit_var(L, state)
        rs = self.p.atom_robots(atom)
        step_of = {r: (k + 1 if self.p.robots.index(r) < j else k) for r in rs}
        forcing = self.forcing and j == 0
        if len(rs) == 1:
            (a,) = rs
            ka = step_of[a]
            support, open_at = [], []
            for c, holds in self.vals.cells_for(L, self.layer[(a, ka)]):
                x = self.at[(a, ka, c)]
                if holds:
                    support.append(x)
                    if forcing:
                        self.clause(-x, v)
                else:
                    open_at.append(x)
            if open_at:  # "v holds by an assumption": counted by the fewest-assumptions search
                o = self.b.var()
                self.open_uses.append(o)
                self.clause(-o, *open_at)
                support.append(o)
            self.clause(-v, *support)
        else:
            a, b = rs
            ka, kb = step_of[a], step_of[b]
            A, B = set(self.layer[(a, ka)]), set(self.layer[(b, kb)])
            pairs = self.vals.pair_map(atom)
            good: dict[int, list[int]] = defaultdict(list)
            for (c1, c2), val in pairs.items():
                if c1 not in A or c2 not in B:
                    continue
                xa, xb = self.at[(a, ka, c1)], self.at[(b, kb, c2)]
                if literal_truth(val, positive):
                    good[c1].append(c2)
                    if forcing:
                        self.clause(-xa, -xb, v)
                elif self.optimistic and not (
                    val is None and self.vals.is_open(atom, positive, {a: c1, b: c2})
                ):
                    self.clause(-v, -xa, -xb)
            if not self.optimistic:
                for c1 in sorted(A):
                    xa = self.at[(a, ka, c1)]
                    self.clause(-v, -xa, *[self.at[(b, kb, c2)] for c2 in good[c1]])
        if self.optimistic and (atom, not positive) in self.lit_set:
            self.clause(-v, -self.lit_var((atom, not positive), state))

    def _dominance(self, k: int) -> None:
        """Split condition for transition k -> k+1 (planner.smt.problem docstring)."""
        split = [self.b.var() for _ in range(1, self.n)]
        for j in range(1, self.n - 1):
            self.clause(-split[j], split[j - 1])  # p >= j+1 implies p >= j
        for j in range(1, self.n):
            a = split[j - 1]
            if time.perf_counter() > self.deadline:
                raise _Late
            for L in self.lits:
                src = state_source(self.p, L[0], j)
                now, nxt = self.lit_var(L, (k, 0)), self.lit_var(L, (k + 1, 0))
                if src == 0:
                    self.clause(a, -nxt, now)
                elif src == 1:
                    self.clause(-a, -now, nxt)
                else:
                    self._define_literal(L, (k, j))
                    m = self.lit_var(L, (k, j))
                    self.clause(-a, -now, m)
                    self.clause(a, -nxt, m)

    # -- solving --------------------------------------------------------------------------
    def solve(self, *, time_limit_s: float = 600.0) -> Outcome:
        t0 = time.perf_counter()
        deadline = self.deadline = t0 + time_limit_s
        try:
            if self.built < 0:
                self.add_layer(0)
                self.clause(self.sub(self.p.formula, 0))
            for K in range(1, self.p.horizon + 1):
                if self.built < K:
                    self.add_layer(K)
                if self.p.min_horizon > K:
                    continue
                assume = [self.end_var(K), *[-self.end_var(j) for j in range(K)]]
                res = self.b.check(assume, deadline=deadline)
                if res is None:
                    return self._outcome(OutcomeStatus.UNKNOWN, K, t0)
                if res:
                    if self.optimistic and self.fewest_open and self.open_uses:
                        return self._fewest_plan(K, assume, t0=t0, deadline=deadline)
                    return self._decode(K, t0, shortest=K)
            return self._outcome(OutcomeStatus.INFEASIBLE, self.p.horizon, t0)
        except _Late:
            return self._outcome(OutcomeStatus.UNKNOWN, max(self.built, 0), t0)
        finally:
            self.b.close()

    def _fewest_plan(self, K: int, assume: list[int], *, t0: float, deadline: float) -> Outcome:
        """The plan of K..K+guide_slack steps assuming the fewest open literals (module
        docstring); the solver's last check (horizon K, ``assume``) was satisfiable.
        """
        b, flags = self.b, self.open_uses
        b.fewest(assume, flags, deadline=deadline)
        best, best_k, best_model = b.count(flags), K, b.model
        for k2 in range(K + 1, min(self.p.horizon, K + self.guide_slack) + 1):
            if best <= GUIDE_FEW or time.perf_counter() >= deadline:
                break
            if self.built < k2:
                try:
                    self.add_layer(k2)
                except _Late:  # no time for longer guides: the best so far
                    break
            longer = [self.end_var(k2), *[-self.end_var(j) for j in range(k2)]]
            if b.check(longer, deadline=deadline):
                b.fewest(longer, flags, deadline=deadline)
                if b.count(flags) <= best - GUIDE_GAIN:  # clearly better, else the shorter
                    best, best_k, best_model = b.count(flags), k2, b.model
        b.model = best_model
        return self._decode(best_k, t0, shortest=K)

    def _outcome(self, status: OutcomeStatus, K: int, t0: float, **kw) -> Outcome:
        cells = {c for (_, _, c) in self.at}
        return Outcome(
            status=status,
            horizon_tried=K,
            cells_in_smt=len(cells),
            time_s=time.perf_counter() - t0,
            **kw,
        )

    def _decode(self, K: int, t0: float, *, shortest: int) -> Outcome:
        """The model's plan of K steps; ``shortest``: the shortest horizon found."""
        val = self.b.value
        steps = []
        for k in range(K + 1):
            step = {}
            for r in self.p.robots:
                hits = [c for c in self.layer[(r, k)] if val(self.at[(r, k, c)])]
                assert len(hits) == 1, f"robot {r} step {k}: {hits}"
                step[r] = hits[0]
            steps.append(step)
        chosen = {}
        for (L, (k, j)), v in self.lit_vars.items():
            if k < K or (k == K and j == 0):
                chosen[(L, (k, j))] = val(v)
        return finish(
            self.p,
            steps,
            chosen,
            optimistic=self.optimistic,
            K=shortest,
            cells_in_smt=len({c for (_, _, c) in self.at}),
            t0=t0,
        )


def _is_neg_lit(g: Formula) -> bool:
    return isinstance(g, Not) and isinstance(g.arg, Atom)


def solve_linear(
    problem: Problem, *, time_limit_s: float = 600.0, optimistic: bool = False,
    fewest_open: bool = False, solver: str = "sat", guide_slack: int = 0,
) -> Outcome:
    """Shortest plan of ``problem`` (see :class:`LinearEncoder`; ``solver``: ``sat`` or ``z3``)."""
    enc = LinearEncoder(
        problem, optimistic=optimistic, fewest_open=fewest_open, solver=solver,
        guide_slack=guide_slack,
    )
    return enc.solve(time_limit_s=time_limit_s)
