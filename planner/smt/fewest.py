"""Among the models of a satisfiable solver, one with few of some Booleans true (heuristic).

The refinement loop asks optimistic problems for a shortest plan that *assumes* as few
undetermined literals as it can: such a plan is closest to a real one, so refining its cells
pays off first (``planner.solve``). Exact minimisation is pigeonhole-hard to refute near the
optimum, so each bound is tried with a capped amount of solver work (Z3's resource limit,
not a wall-clock cap: the choice is the same on a loaded machine) and a try that runs out counts
as "no better model". Whatever model comes back satisfies the solver's constraints: only the choice
among plans is heuristic, never the plan's validity.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import z3

# Work cap of one bound check, in Z3 resource units (its ``rlimit``, counted from the check's
# start): about 0.1 s of one core of the 2-core development machine. Work, not wall time, so
# the plan chosen does not depend on how loaded the machine is.
TRY_RLIMIT = 1_000_000


def fewest_true(
    solver: z3.Solver, assume: Sequence[z3.BoolRef], flags: Sequence[z3.BoolRef], *, deadline: float
) -> z3.ModelRef:
    """A model of ``solver`` under ``assume`` with few ``flags`` true.

    Binary search on ``AtMost(flags, m)``, each bound behind a fresh assumption literal (the
    solver keeps its other constraints). The solver's last check must have been satisfiable
    under ``assume``; its model is the starting point and the fallback.

    Args:
        solver: a solver whose last ``check(*assume)`` returned sat.
        assume: the assumption literals of that check.
        flags: the Booleans to keep false.
        deadline: ``time.perf_counter()`` value after which no more bounds are tried.
    """
    best_model = solver.model()
    best, lo = _count(best_model, flags), 0
    try:
        while lo < best:
            left = deadline - time.perf_counter()
            if left <= 0:
                break
            m = (lo + best) // 2
            guard = z3.FreshBool("atmost")
            solver.add(z3.Implies(guard, z3.AtMost(*flags, m)))
            solver.set("timeout", max(1, int(left * 1000)))  # the caller's deadline: a net
            solver.set("rlimit", TRY_RLIMIT)
            if solver.check(*assume, guard) == z3.sat:
                best_model = solver.model()
                best = _count(best_model, flags)
            else:
                lo = m + 1
    finally:
        solver.set("rlimit", 0)  # later checks of this solver: no work cap
    return best_model


def _count(model: z3.ModelRef, flags: Sequence[z3.BoolRef]) -> int:
    return sum(z3.is_true(model.eval(f, model_completion=True)) for f in flags)
