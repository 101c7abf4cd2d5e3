"""The ``linear`` encoding: Boolean positions, one-step recurrences, one incremental solver.

* Positions: one Bool per (robot, step, cell), created only when the cell's BFS distance from
  the start is <= step; exactly one per (robot, step) (a cardinality constraint).
* Mobility (eq. 7) both ways: a robot at cell i at step k+1 was at i or a neighbour at step k,
  and a robot at i at step k is at i or a neighbour at step k+1.
* Literals: one Bool per (NNF literal, state); a positive ``visible`` literal only from FULL
  cells (pairs), a negative one only from OCCLUDED ones (eq. 8 / 9, three-valued).
* Spec: one Bool per (subformula, step), implied by its one-step recurrence (NNF is monotone,
  so implication suffices), with ``end_k`` marking the last step:
  F ψ_k -> ψ_k | (!end_k & Fψ_{k+1}); G ψ_k -> ψ_k & (end_k | Gψ_{k+1});
  (φ U ψ)_k -> ψ_k | (φ_k & !end_k & U_{k+1}); (φ R ψ)_k -> ψ_k & (φ_k | end_k | R_{k+1});
  X ψ_k -> !end_k & ψ_{k+1}; WX ψ_k -> end_k | ψ_{k+1}.
* Horizons 1..H on one solver, assuming end_K and !end_j (j < K): the first plan is shortest.
"""

from __future__ import annotations

import time
from collections import defaultdict

import z3
from z3 import z3core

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
from planner.smt.fewest import fewest_true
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


class LinearEncoder:
    """Incremental encoder; ``solve`` tries horizons 1..H."""

    def __init__(
        self, problem: Problem, *, optimistic: bool = False, fewest_open: bool = False
    ) -> None:
        self.p = problem
        self.optimistic = optimistic
        self.fewest_open = fewest_open
        self.n = len(problem.robots)
        self.dist = {r: reach_distances(problem, r) for r in problem.robots}
        self.vals = Values(problem, optimistic, self.dist)
        self.solver = z3.Solver()
        self.at: dict[tuple[str, int, int], z3.BoolRef] = {}
        self.layer: dict[tuple[str, int], list[int]] = {}
        self.lits = literals(problem.formula)
        self.lit_vars: dict[tuple[Literal, State], z3.BoolRef] = {}
        self.sub_vars: dict[tuple[Formula, int], z3.BoolRef] = {}
        self.end: dict[int, z3.BoolRef] = {}
        self.nodes = [
            g
            for g in subformulas(problem.formula)
            if not isinstance(g, Atom | Const) and not _is_neg_lit(g)
        ]
        self.forcing = problem.safe_between_steps and self.n > 1
        self._nbrs: dict[int, list[int]] = {}
        self._neg: dict[int, z3.BoolRef] = {}
        self.open_uses: list[z3.BoolRef] = []  # one-robot literals that hold by assumption
        self.built = -1

    # -- clauses --------------------------------------------------------------------------
    def neg(self, x: z3.BoolRef) -> z3.BoolRef:
        """``Not(x)`` for a variable, built once."""
        key = x.get_id()
        if key not in self._neg:
            self._neg[key] = z3.Not(x)
        return self._neg[key]

    def clause(self, *lits: z3.BoolRef) -> None:
        """Assert ``Or(*lits)`` through the C API (the Python wrapper costs ~15x more)."""
        ctx = self.solver.ctx.ref()
        arr = (z3core.Ast * len(lits))(*[x.as_ast() for x in lits])
        z3core.Z3_solver_assert(ctx, self.solver.solver, z3core.Z3_mk_or(ctx, len(lits), arr))

    # -- variables ------------------------------------------------------------------------
    def nbrs(self, c: int) -> list[int]:
        if c not in self._nbrs:
            self._nbrs[c] = list(self.p.neighbors(c))
        return self._nbrs[c]

    def end_var(self, k: int) -> z3.BoolRef:
        if k not in self.end:
            self.end[k] = z3.Bool(f"end_{k}")
        return self.end[k]

    def lit_var(self, L: Literal, state: State) -> z3.BoolRef:
        key = (L, state)
        if key not in self.lit_vars:
            sign = "p" if L[1] else "n"
            self.lit_vars[key] = z3.Bool(f"{sign}:{L[0]}@{state[0]}.{state[1]}")
        return self.lit_vars[key]

    def sub(self, g: Formula, k: int) -> z3.BoolRef:
        if isinstance(g, Const):
            return z3.BoolVal(g.value)
        if isinstance(g, Atom):
            return self.lit_var((g, True), (k, 0))
        if isinstance(g, Not) and isinstance(g.arg, Atom):
            return self.lit_var((g.arg, False), (k, 0))
        key = (g, k)
        if key not in self.sub_vars:
            self.sub_vars[key] = z3.Bool(f"f{len(self.sub_vars)}@{k}")
        return self.sub_vars[key]

    # -- layers ---------------------------------------------------------------------------
    def add_layer(self, k: int) -> None:
        s = self.solver
        for r in self.p.robots:
            cells = sorted(c for c, d in self.dist[r].items() if d <= k)
            self.layer[(r, k)] = cells
            vs = [self._new_at(r, k, c) for c in cells]
            if not vs:
                s.add(z3.BoolVal(False))
                continue
            s.add(z3.Or(*vs))
            if len(vs) > 1:
                s.add(z3.AtMost(*vs, 1))
            if k > 0:
                for c in cells:
                    prev = [
                        self.at[(r, k - 1, j)]
                        for j in [c, *self.nbrs(c)]
                        if (r, k - 1, j) in self.at
                    ]
                    self.clause(self.neg(self.at[(r, k, c)]), *prev)
                for c in self.layer[(r, k - 1)]:
                    nxt = [self.at[(r, k, j)] for j in [c, *self.nbrs(c)] if (r, k, j) in self.at]
                    self.clause(self.neg(self.at[(r, k - 1, c)]), *nxt)
        if k > 0 and self.p.exclusive and self.n > 1:
            self._exclusive(k)
        for L in self.lits:
            self._define_literal(L, (k, 0))
        if k > 0 and self.p.safe_between_steps and self.n > 1:
            self._dominance(k - 1)
        end_k = self.end_var(k)
        for g in self.nodes:
            s.add(z3.Implies(self.sub(g, k), self._definition(g, k, end_k)))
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
                                self.clause(
                                    self.neg(self.at[(a, k, c)]), self.neg(self.at[(b, kb, d)])
                                )

    def _new_at(self, r: str, k: int, c: int) -> z3.BoolRef:
        v = z3.Bool(f"at:{r}@{k}={c}")
        self.at[(r, k, c)] = v
        return v

    def _definition(self, g: Formula, k: int, end_k: z3.BoolRef) -> z3.BoolRef:
        if isinstance(g, And):
            return z3.And(self.sub(g.left, k), self.sub(g.right, k))
        if isinstance(g, Or):
            return z3.Or(self.sub(g.left, k), self.sub(g.right, k))
        if isinstance(g, Next):
            return z3.And(z3.Not(end_k), self.sub(g.arg, k + 1))
        if isinstance(g, WeakNext):
            return z3.Or(end_k, self.sub(g.arg, k + 1))
        if isinstance(g, Eventually):
            return z3.Or(self.sub(g.arg, k), z3.And(z3.Not(end_k), self.sub(g, k + 1)))
        if isinstance(g, Always):
            return z3.And(self.sub(g.arg, k), z3.Or(end_k, self.sub(g, k + 1)))
        if isinstance(g, Until):
            return z3.Or(
                self.sub(g.right, k), z3.And(self.sub(g.left, k), z3.Not(end_k), self.sub(g, k + 1))
            )
        if isinstance(g, Release):
            return z3.And(
                self.sub(g.right, k), z3.Or(self.sub(g.left, k), end_k, self.sub(g, k + 1))
            )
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
                        self.clause(self.neg(x), v)
                else:
                    open_at.append(x)
            if open_at:  # "v holds by an assumption": counted by the fewest-assumptions search
                o = z3.Bool(f"open:{v}")
                self.open_uses.append(o)
                self.clause(self.neg(o), *open_at)
                support.append(o)
            self.clause(self.neg(v), *support)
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
                        self.clause(self.neg(xa), self.neg(xb), v)
                elif self.optimistic and not (
                    val is None and self.vals.is_open(atom, positive, {a: c1, b: c2})
                ):
                    self.clause(self.neg(v), self.neg(xa), self.neg(xb))
            if not self.optimistic:
                for c1 in sorted(A):
                    xa = self.at[(a, ka, c1)]
                    self.clause(self.neg(v), self.neg(xa), *[self.at[(b, kb, c2)] for c2 in good[c1]])
        if self.optimistic and (atom, not positive) in self.lits:
            self.clause(self.neg(v), self.neg(self.lit_var((atom, not positive), state)))

    def _dominance(self, k: int) -> None:
        """Split condition for transition k -> k+1 (planner.smt.problem docstring)."""
        split = [z3.Bool(f"split:{k}>={j}") for j in range(1, self.n)]
        for j in range(1, self.n - 1):
            self.clause(self.neg(split[j]), split[j - 1])  # p >= j+1 implies p >= j
        for j in range(1, self.n):
            a = split[j - 1]
            for L in self.lits:
                src = state_source(self.p, L[0], j)
                now, nxt = self.lit_var(L, (k, 0)), self.lit_var(L, (k + 1, 0))
                if src == 0:
                    self.clause(a, self.neg(nxt), now)
                elif src == 1:
                    self.clause(self.neg(a), self.neg(now), nxt)
                else:
                    self._define_literal(L, (k, j))
                    m = self.lit_var(L, (k, j))
                    self.clause(self.neg(a), self.neg(now), m)
                    self.clause(a, self.neg(nxt), m)

    # -- solving --------------------------------------------------------------------------
    def solve(self, *, time_limit_s: float = 600.0) -> Outcome:
        t0 = time.perf_counter()
        if self.built < 0:
            self.add_layer(0)
            self.solver.add(self.sub(self.p.formula, 0))
        for K in range(1, self.p.horizon + 1):
            if self.built < K:
                self.add_layer(K)
            if self.p.min_horizon > K:
                continue
            left = time_limit_s - (time.perf_counter() - t0)
            if left <= 0:
                return self._outcome(OutcomeStatus.UNKNOWN, K, t0)
            self.solver.set("timeout", max(1, int(left * 1000)))
            assume = [self.end_var(K), *[z3.Not(self.end_var(j)) for j in range(K)]]
            res = self.solver.check(*assume)
            if res == z3.sat:
                model = self.solver.model()
                if self.optimistic and self.fewest_open and self.open_uses:
                    model = fewest_true(self.solver, assume, self.open_uses, deadline=t0 + time_limit_s)
                return self._decode(K, t0, model)
            if res == z3.unknown:
                return self._outcome(OutcomeStatus.UNKNOWN, K, t0)
        return self._outcome(OutcomeStatus.INFEASIBLE, self.p.horizon, t0)

    def _outcome(self, status: OutcomeStatus, K: int, t0: float, **kw) -> Outcome:
        cells = {c for (_, _, c) in self.at}
        return Outcome(
            status=status,
            horizon_tried=K,
            cells_in_smt=len(cells),
            time_s=time.perf_counter() - t0,
            **kw,
        )

    def _decode(self, K: int, t0: float, m: z3.ModelRef) -> Outcome:
        steps = []
        for k in range(K + 1):
            step = {}
            for r in self.p.robots:
                hits = [c for c in self.layer[(r, k)] if z3.is_true(m.eval(self.at[(r, k, c)]))]
                assert len(hits) == 1, f"robot {r} step {k}: {hits}"
                step[r] = hits[0]
            steps.append(step)
        chosen = {}
        for (L, (k, j)), v in self.lit_vars.items():
            if k < K or (k == K and j == 0):
                chosen[(L, (k, j))] = z3.is_true(m.eval(v, model_completion=True))
        return finish(
            self.p,
            steps,
            chosen,
            optimistic=self.optimistic,
            K=K,
            cells_in_smt=len({c for (_, _, c) in self.at}),
            t0=t0,
        )


def _is_neg_lit(g: Formula) -> bool:
    return isinstance(g, Not) and isinstance(g.arg, Atom)


def solve_linear(
    problem: Problem,
    *,
    optimistic: bool = False,
    time_limit_s: float = 600.0,
    fewest_open: bool = False,
) -> Outcome:
    """Shortest plan of ``problem`` (see :class:`LinearEncoder`)."""
    enc = LinearEncoder(problem, optimistic=optimistic, fewest_open=fewest_open)
    return enc.solve(time_limit_s=time_limit_s)
