"""The ``paper`` encoding (§4.3): enumerated-sort positions and Algorithm 2's expansion.

* ``at(r)^k`` is a constant of an EnumSort over every allowed cell of robot r (no
  reachability pruning, as in the paper); start ``at(r)^0 = start``.
* Mobility eq. 7: ``at(r)^{k+1} = i -> at(r)^k = i | OR_{j in nbrs(i)} at(r)^k = j``.
* Visibility eq. 8 / 9: a status variable ``V(atom)^k`` of sort {FULL, OCC, UNDET};
  ``at(a)^k = p -> V = label(p)`` (pairs: ``at(a)^k = p1 & at(b)^k = p2 -> V = label``). A
  positive literal is ``V = FULL``, a negative one ``V = OCC`` (``in``: FULL = inside).
* Spec: ExpandLTL(φ, min, max) (Algorithm 2) with F / G the practically-eventually / always of
  eq. 6 over min..max, U / R / X / WX expanded the same way, no sharing.
* A fixed horizon per solver; horizons 1..H are tried in turn (a fresh solver each).
"""

from __future__ import annotations

import itertools
import time

import z3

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
)
from planner.smt.plancheck import finish
from planner.smt.problem import (
    Literal,
    Outcome,
    OutcomeStatus,
    Problem,
    State,
    literals,
    state_source,
)

_COUNTER = itertools.count()


class PaperEncoder:
    """One fixed-horizon encoding (build once, check once)."""

    def __init__(self, problem: Problem, horizon: int, *, optimistic: bool = False) -> None:
        self.p = problem
        self.K = horizon
        self.optimistic = optimistic
        self.n = len(problem.robots)
        self.lits = literals(problem.formula)
        self.lit_set = frozenset(self.lits)
        self.solver = z3.Solver()
        tag = next(_COUNTER)
        self.vis_sort, (self.FULL, self.OCC, self.UNDET) = z3.EnumSort(
            f"Vis{tag}", ["FULL", "OCC", "UNDET"]
        )
        self.consts: dict[str, dict[int, z3.ExprRef]] = {}
        self.ids: dict[str, dict[str, int]] = {}
        self.at: dict[str, list[z3.ExprRef]] = {}
        self.allowed = {r: sorted(set(problem.cells[r])) for r in problem.robots}
        for r in problem.robots:
            cells = self.allowed[r]
            sort, members = z3.EnumSort(f"Cell{tag}_{r}", [f"c{c}" for c in cells])
            self.consts[r] = dict(zip(cells, members))
            self.ids[r] = {str(m): c for c, m in zip(cells, members)}
            self.at[r] = [z3.Const(f"at_{r}_{k}", sort) for k in range(horizon + 1)]
        self.vis: dict[tuple[Atom, State], z3.ExprRef] = {}
        self._pairs: dict[Atom, dict] = {}
        self._build()

    # -- pieces ---------------------------------------------------------------------------
    def is_at(self, r: str, k: int, c: int) -> z3.BoolRef:
        return self.at[r][k] == self.consts[r][c]

    def status_of(self, value) -> z3.ExprRef:
        return self.FULL if value is True else self.OCC if value is False else self.UNDET

    def lit(self, L: Literal, state: State) -> z3.BoolRef:
        atom, positive = L
        k, j = state
        if j:
            src = state_source(self.p, atom, j)
            if src is not None:
                state = (k + src, 0)
        v = self._vis(atom, state)
        return v == (self.FULL if positive else self.OCC)

    def _vis(self, atom: Atom, state: State) -> z3.ExprRef:
        key = (atom, state)
        if key not in self.vis:
            self.vis[key] = z3.Const(f"V_{atom}_{state[0]}_{state[1]}", self.vis_sort)
            self._visibility(atom, state, self.vis[key])
        return self.vis[key]

    def _open(self, atom: Atom, positive: bool, cells: dict[str, int]) -> bool:
        return self.optimistic and self.p.is_open(atom, positive, cells)

    def _undetermined(self, v: z3.ExprRef, atom: Atom, cells: dict[str, int]) -> z3.BoolRef:
        """An undetermined value: UNDET, or FULL / OCC where that literal is open."""
        options = [v == self.UNDET]
        options += [v == self.FULL] if self._open(atom, True, cells) else []
        options += [v == self.OCC] if self._open(atom, False, cells) else []
        return z3.Or(*options)

    def _visibility(self, atom: Atom, state: State, v: z3.ExprRef) -> None:
        """Eq. 8 (one robot) / eq. 9 (two robots) for one atom in one state."""
        s = self.solver
        k, j = state
        rs = self.p.atom_robots(atom)
        step_of = {r: (k + 1 if self.p.robots.index(r) < j else k) for r in rs}
        if len(rs) == 1:
            (a,) = rs
            for c in self.allowed[a]:
                val = self.p.atom_value(atom, {a: c})
                here = self.is_at(a, step_of[a], c)
                if val is None and self.optimistic:
                    s.add(z3.Implies(here, self._undetermined(v, atom, {a: c})))
                    continue
                s.add(z3.Implies(here, v == self.status_of(val)))
            return
        a, b = rs
        ka, kb = step_of[a], step_of[b]
        pairs = self._pair_map(atom)
        support: dict[bool, list[z3.BoolRef]] = {True: [], False: []}
        for (c1, c2), val in pairs.items():
            if c1 not in self.consts[a] or c2 not in self.consts[b]:
                continue
            both = z3.And(self.is_at(a, ka, c1), self.is_at(b, kb, c2))
            if val is None and self.optimistic:
                s.add(z3.Implies(both, self._undetermined(v, atom, {a: c1, b: c2})))
                continue
            s.add(z3.Implies(both, v == self.status_of(val)))
            if val is not None:
                support[val].append(both)
        if not self.optimistic:  # unlabelled pairs are undetermined
            s.add(z3.Implies(v == self.FULL, z3.Or(*support[True])))
            s.add(z3.Implies(v == self.OCC, z3.Or(*support[False])))

    def _pair_map(self, atom: Atom) -> dict:
        if atom not in self._pairs:
            self._pairs[atom] = self.p.pair_table(atom, self.allowed)
        return self._pairs[atom]

    def expand(self, g: Formula, lo: int) -> z3.BoolRef:
        """ExpandLTL(g, lo, K) of Algorithm 2 (extended to U, R, X, WX)."""
        K = self.K
        if isinstance(g, Const):
            return z3.BoolVal(g.value)
        if isinstance(g, Atom):
            return self.lit((g, True), (lo, 0))
        if isinstance(g, Not) and isinstance(g.arg, Atom):
            return self.lit((g.arg, False), (lo, 0))
        if isinstance(g, And):
            return z3.And(self.expand(g.left, lo), self.expand(g.right, lo))
        if isinstance(g, Or):
            return z3.Or(self.expand(g.left, lo), self.expand(g.right, lo))
        if isinstance(g, Eventually):
            return z3.Or(*[self.expand(g.arg, k) for k in range(lo, K + 1)])
        if isinstance(g, Always):
            return z3.And(*[self.expand(g.arg, k) for k in range(lo, K + 1)])
        if isinstance(g, Until):
            return z3.Or(
                *[
                    z3.And(self.expand(g.right, k), *[self.expand(g.left, i) for i in range(lo, k)])
                    for k in range(lo, K + 1)
                ]
            )
        if isinstance(g, Release):
            return z3.And(
                *[
                    z3.Or(self.expand(g.right, k), *[self.expand(g.left, i) for i in range(lo, k)])
                    for k in range(lo, K + 1)
                ]
            )
        if isinstance(g, Next):
            return self.expand(g.arg, lo + 1) if lo < K else z3.BoolVal(False)
        if isinstance(g, WeakNext):
            return self.expand(g.arg, lo + 1) if lo < K else z3.BoolVal(True)
        raise ValueError(f"not an NNF node: {g}")

    def _build(self) -> None:
        s, p, K = self.solver, self.p, self.K
        for r in p.robots:
            starts = [c for c in p.starts(r) if c in self.consts[r]]
            s.add(z3.Or(*[self.is_at(r, 0, c) for c in starts]))
            for k in range(K):
                for i in self.allowed[r]:
                    prev = [self.is_at(r, k, i)]
                    prev += [
                        self.is_at(r, k, j)
                        for j in p.neighbors(i)
                        if j in self.consts[r] and j != i
                    ]
                    s.add(z3.Implies(self.is_at(r, k + 1, i), z3.Or(*prev)))
        if p.safe_between_steps and self.n > 1:
            for k in range(K):
                self._dominance(k)
        if p.exclusive and self.n > 1:
            for i, a in enumerate(p.robots):
                for b in p.robots[i + 1 :]:
                    for c in self.consts[a]:
                        for d in (d for d in p.clashes(c) if d in self.consts[b]):
                            for k in range(1, K + 1):
                                s.add(z3.Not(z3.And(self.is_at(a, k, c), self.is_at(b, k, d))))
                                s.add(z3.Not(z3.And(self.is_at(a, k, c), self.is_at(b, k - 1, d))))
        s.add(self.expand(p.formula, 0))

    def _dominance(self, k: int) -> None:
        s = self.solver
        split = [z3.Bool(f"split_{k}_{j}") for j in range(1, self.n)]
        for j in range(1, self.n - 1):
            s.add(z3.Implies(split[j], split[j - 1]))
        for j in range(1, self.n):
            a = split[j - 1]
            for L in self.lits:
                now, nxt, m = self.lit(L, (k, 0)), self.lit(L, (k + 1, 0)), self.lit(L, (k, j))
                s.add(z3.Implies(z3.And(a, now), m))
                s.add(z3.Implies(z3.And(z3.Not(a), nxt), m))

    # -- solving --------------------------------------------------------------------------
    def check(self, time_limit_s: float):
        self.solver.set("timeout", max(1, int(time_limit_s * 1000)))
        return self.solver.check()

    def decode(self) -> tuple[list[dict[str, int]], dict]:
        m = self.solver.model()
        steps = [
            {
                r: self.ids[r][str(m.eval(self.at[r][k], model_completion=True))]
                for r in self.p.robots
            }
            for k in range(self.K + 1)
        ]
        chosen = {}
        for (atom, state), v in self.vis.items():
            val = m.eval(v, model_completion=True)
            for positive in (True, False):
                if (atom, positive) in self.lit_set:
                    want = self.FULL if positive else self.OCC
                    chosen[((atom, positive), state)] = z3.is_true(m.eval(val == want))
        return steps, chosen


def solve_paper(
    problem: Problem, *, optimistic: bool = False, time_limit_s: float = 600.0
) -> Outcome:
    """Try horizons 1..H, a fresh fixed-horizon encoding each (the paper's procedure)."""
    t0 = time.perf_counter()
    cells = len(set().union(*[set(problem.cells[r]) for r in problem.robots]))
    for K in range(problem.min_horizon, problem.horizon + 1):
        left = time_limit_s - (time.perf_counter() - t0)
        if left <= 0:
            return Outcome(
                status=OutcomeStatus.UNKNOWN,
                horizon_tried=K,
                cells_in_smt=cells,
                time_s=time.perf_counter() - t0,
            )
        enc = PaperEncoder(problem, K, optimistic=optimistic)
        left = time_limit_s - (time.perf_counter() - t0)
        res = enc.check(max(left, 0.001))
        if res == z3.sat:
            steps, chosen = enc.decode()
            return finish(
                problem, steps, chosen, optimistic=optimistic, K=K, cells_in_smt=cells, t0=t0
            )
        if res == z3.unknown:
            return Outcome(
                status=OutcomeStatus.UNKNOWN,
                horizon_tried=K,
                cells_in_smt=cells,
                time_s=time.perf_counter() - t0,
            )
    return Outcome(
        status=OutcomeStatus.INFEASIBLE,
        horizon_tried=problem.horizon,
        cells_in_smt=cells,
        time_s=time.perf_counter() - t0,
    )
