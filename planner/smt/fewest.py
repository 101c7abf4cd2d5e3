"""Among the models of a satisfiable solver, one with few of some Booleans true (heuristic).

The refinement loop asks optimistic problems for a shortest plan that *assumes* as few
undetermined literals as it can: such a plan is closest to a real one, so refining its cells
pays off first (``planner.solve``). Exact minimisation is pigeonhole-hard to refute near the
optimum, so each bound is tried with a capped amount of solver work (Z3's resource limit
here, a conflict budget on CaDiCaL in ``planner.smt.backends``; not a wall-clock cap: the
choice is the same on a loaded machine) and a try that runs out counts as "no better model". Whatever model comes back satisfies the solver's constraints: only the choice
among plans is heuristic, never the plan's validity.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import z3

# Work cap of one bound check, in Z3 resource units (its ``rlimit``, counted from the check's
# start): about 0.1 s of one core of the 2-core development machine. Work, not wall time, so
# the plan chosen does not depend on how loaded the machine is.
TRY_RLIMIT = 1_000_000


def fewest_search(
    best: int, try_bound: Callable[[int], int | None], *, deadline: float, below: int | None = None
) -> None:
    """Binary search for a model with few flags true, from a model with ``best`` of them.

    ``try_bound(m)`` looks for a model with at most m flags true under a work cap: it keeps
    that model and returns its count, or returns None (none found within the cap: counted as
    "no better model"). Only bounds below ``below`` are tried (None: any). The search stops at
    ``deadline`` (a ``time.perf_counter()`` value); the best model kept is the result.
    """
    lo = 0
    while lo < best and time.perf_counter() < deadline:
        m = (lo + best) // 2
        if below is not None:
            m = min(m, below - 1)
            if m < lo:
                break
        got = try_bound(m)
        if got is None:
            lo = m + 1
        else:
            best = got


def fewest_true(
    solver: z3.Solver, assume: Sequence[z3.BoolRef], flags: Sequence[z3.BoolRef], *, deadline: float
) -> z3.ModelRef:
    """A model of ``solver`` under ``assume`` with few ``flags`` true.

    :func:`fewest_search` on ``AtMost(flags, m)``, each bound behind a fresh assumption literal
    (the solver keeps its other constraints). The solver's last check must have been
    satisfiable under ``assume``; its model is the starting point and the fallback.

    Args:
        solver: a solver whose last ``check(*assume)`` returned sat.
        assume: the assumption literals of that check.
        flags: the Booleans to keep false.
        deadline: ``time.perf_counter()`` value after which no more bounds are tried.
    """
    kept = [solver.model()]

    def try_bound(m: int) -> int | None:
        guard = z3.FreshBool("atmost")
        solver.add(z3.Implies(guard, z3.AtMost(*flags, m)))
        left = deadline - time.perf_counter()
        solver.set("timeout", max(1, int(left * 1000)))  # the caller's deadline: a net
        solver.set("rlimit", TRY_RLIMIT)
        if solver.check(*assume, guard) != z3.sat:
            return None
        kept.append(solver.model())
        return _count(kept[-1], flags)

    try:
        fewest_search(_count(kept[0], flags), try_bound, deadline=deadline)
    finally:
        solver.set("rlimit", 0)  # later checks of this solver: no work cap
    return kept[-1]


def _count(model: z3.ModelRef, flags: Sequence[z3.BoolRef]) -> int:
    return sum(z3.is_true(model.eval(f, model_completion=True)) for f in flags)
