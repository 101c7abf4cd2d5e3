"""Propositional back ends of the ``linear`` encoding: CaDiCaL (PySAT) or Z3, one interface.

The encoder (``planner.smt.linear``) writes clauses over integer literals (DIMACS style: a
variable is a positive int, its negation the negative int) and at-most-one constraints; a
back end solves them under assumption literals and reads the model.

* :class:`SatBackend` (the default): CaDiCaL 1.9.5 through PySAT, at-most-one as a sequential
  counter, the fewest-true search on an incremental totalizer. Work caps are conflict budgets,
  and a time limit is checked between budgets of :data:`CHECK_CONFLICTS` conflicts.
* :class:`Z3Backend`: the same clauses through Z3's C API (``AtMost`` pseudo-Boolean
  constraints, :func:`planner.smt.fewest.fewest_true`); kept for the ablation of
  ``parkrangers bench`` and for cross-checks in the tests.

Both see the same clauses, so both have the same models; they may return different ones (the
plan chosen among equally short ones is a heuristic; any model satisfies the encoding).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any, Protocol

import z3
from pysat.card import CardEnc, EncType, ITotalizer
from pysat.solvers import Solver
from z3 import z3core

from planner.smt.fewest import fewest_search, fewest_true

BACKENDS = ("sat", "z3")
CHECK_CONFLICTS = 20_000  # conflicts between two looks at the clock in a SAT check
# Work cap of one bound check of the fewest-true search, in conflicts (deterministic, like
# Z3's rlimit in planner.smt.fewest: the choice does not depend on the machine's load).
TRY_CONFLICTS = 10_000
FEWEST_BOUND = 64  # the fewest-true search tries bounds below this (the totalizer's size)


class Backend(Protocol):
    """What the ``linear`` encoder needs from a solver."""

    def var(self) -> int: ...

    def clause(self, lits: Sequence[int]) -> None: ...

    def at_most_one(self, lits: Sequence[int]) -> None: ...

    def check(self, assume: Sequence[int], *, deadline: float) -> bool | None: ...

    def fewest(self, assume: Sequence[int], flags: Sequence[int], *, deadline: float) -> None: ...

    def value(self, v: int) -> bool: ...

    def count(self, flags: Sequence[int]) -> int: ...

    def prefer_false(self, lits: Sequence[int]) -> None: ...

    model: Any  # the current model (saved and put back by the encoder)

    def close(self) -> None: ...


def backend(name: str) -> Backend:
    """A fresh solver of the named back end (``sat`` or ``z3``)."""
    if name == "sat":
        return SatBackend()
    if name == "z3":
        return Z3Backend()
    raise ValueError(f"SAT back end must be one of {BACKENDS}, got {name!r}")


class SatBackend:
    """CaDiCaL 1.9.5 (PySAT), incremental under assumptions."""

    def __init__(self) -> None:
        self.s = Solver(name="cadical195")
        self.n = 0
        self.model: list[int] = []

    def var(self) -> int:
        self.n += 1
        return self.n

    def clause(self, lits: Sequence[int]) -> None:
        self.s.add_clause(lits)

    def at_most_one(self, lits: Sequence[int]) -> None:
        if len(lits) <= 5:  # pairwise: at most 10 binary clauses
            for i, a in enumerate(lits):
                for b in lits[i + 1 :]:
                    self.s.add_clause([-a, -b])
            return
        enc = CardEnc.atmost(list(lits), bound=1, top_id=self.n, encoding=EncType.seqcounter)
        self.n = max(self.n, enc.nv)
        self.s.append_formula(enc.clauses)

    def check(self, assume: Sequence[int], *, deadline: float) -> bool | None:
        """Satisfiable under ``assume`` (True / False), or None when ``deadline`` passed."""
        while time.perf_counter() < deadline:
            self.s.conf_budget(CHECK_CONFLICTS)
            res = self.s.solve_limited(assumptions=list(assume))
            if res is not None:
                if res:
                    self.model = self.s.get_model() or []
                return res
        return None

    def fewest(self, assume: Sequence[int], flags: Sequence[int], *, deadline: float) -> None:
        """Keep as model one with few ``flags`` true (binary search on the bound, each try
        capped at :data:`TRY_CONFLICTS`; a capped try counts as "no better model"). Bounds
        are searched below :data:`FEWEST_BOUND` only (the totalizer grows with the bound:
        above it the first model, found deciding the flags false first, is kept). The last
        check must have been satisfiable under ``assume``.
        """
        best = self._count(self.model, flags)
        if best == 0:
            return
        tot = ITotalizer(lits=list(flags), ubound=min(best, FEWEST_BOUND), top_id=self.n)
        kept = [self.model]

        def try_bound(m: int) -> int | None:
            self.s.conf_budget(TRY_CONFLICTS)
            if not self.s.solve_limited(assumptions=[*assume, -tot.rhs[m]]):
                return None
            kept.append(self.s.get_model() or [])
            return self._count(kept[-1], flags)

        try:
            self.n = max(self.n, tot.top_id)
            self.s.append_formula(tot.cnf.clauses)
            fewest_search(best, try_bound, deadline=deadline, below=FEWEST_BOUND)
        finally:
            tot.delete()
        self.model = kept[-1]

    @staticmethod
    def _count(model: list[int], flags: Sequence[int]) -> int:
        return sum(1 for f in flags if f <= len(model) and model[f - 1] > 0)

    def count(self, flags: Sequence[int]) -> int:
        """How many of the variables ``flags`` the model sets true."""
        return self._count(self.model, flags)

    def prefer_false(self, lits: Sequence[int]) -> None:
        """Decide these variables false first (a search heuristic: the models are the same)."""
        self.s.set_phases([-v for v in lits])

    def value(self, v: int) -> bool:
        """The model's value of literal ``v`` (variables the solver never saw are false)."""
        a = abs(v)
        pos = a <= len(self.model) and self.model[a - 1] > 0
        return pos if v > 0 else not pos

    def close(self) -> None:
        self.s.delete()


class Z3Backend:
    """Z3's solver, clauses asserted through the C API (the Python wrapper costs ~15x more)."""

    def __init__(self) -> None:
        self.s = z3.Solver()
        self.vars: list[z3.BoolRef] = [z3.BoolVal(True)]  # index 0 unused
        self.negs: dict[int, z3.BoolRef] = {}
        self.model: z3.ModelRef | None = None

    def var(self) -> int:
        self.vars.append(z3.Bool(f"v{len(self.vars)}"))
        return len(self.vars) - 1

    def ast(self, lit: int) -> z3.BoolRef:
        if lit > 0:
            return self.vars[lit]
        if lit not in self.negs:
            self.negs[lit] = z3.Not(self.vars[-lit])
        return self.negs[lit]

    def clause(self, lits: Sequence[int]) -> None:
        ctx = self.s.ctx.ref()
        arr = (z3core.Ast * len(lits))(*[self.ast(x).as_ast() for x in lits])
        z3core.Z3_solver_assert(ctx, self.s.solver, z3core.Z3_mk_or(ctx, len(lits), arr))

    def at_most_one(self, lits: Sequence[int]) -> None:
        self.s.add(z3.AtMost(*[self.ast(x) for x in lits], 1))

    def check(self, assume: Sequence[int], *, deadline: float) -> bool | None:
        left = deadline - time.perf_counter()
        if left <= 0:
            return None
        self.s.set("timeout", max(1, int(left * 1000)))
        res = self.s.check(*[self.ast(x) for x in assume])
        if res == z3.sat:
            self.model = self.s.model()
            return True
        return None if res == z3.unknown else False

    def fewest(self, assume: Sequence[int], flags: Sequence[int], *, deadline: float) -> None:
        self.model = fewest_true(
            self.s, [self.ast(x) for x in assume], [self.ast(x) for x in flags], deadline=deadline
        )

    def value(self, v: int) -> bool:
        assert self.model is not None
        return bool(z3.is_true(self.model.eval(self.ast(v), model_completion=True)))

    def count(self, flags: Sequence[int]) -> int:
        return sum(self.value(f) for f in flags)

    def prefer_false(self, lits: Sequence[int]) -> None:
        """No phase hints on Z3 (its fewest-true search starts from its own model)."""

    def close(self) -> None:
        self.model = None
