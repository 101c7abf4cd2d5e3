"""SMT planning (paper §4.3): the only z3 and SAT-solver importer in the planner.

``solve(problem, encoding=..., optimistic=...)`` turns a :class:`Problem` (cell graph, start,
three-valued atom values, NNF formula, horizon) into an :class:`Outcome` (status, the cell of
every robot at steps 0..K, and, for optimistic solves, the undetermined literals relied upon).
Encodings: ``linear`` (default; planner.smt.linear) and ``paper`` (planner.smt.paper). The
``linear`` encoding is propositional and is solved by CaDiCaL (``solver="sat"``, default) or
Z3 (``solver="z3"``; planner.smt.backends); the ``paper`` encoding is solved by Z3.
"""

from __future__ import annotations

from planner.smt.backends import BACKENDS
from planner.smt.linear import solve_linear
from planner.smt.paper import solve_paper
from planner.smt.problem import Outcome, OutcomeStatus, Problem, Use

ENCODINGS = ("linear", "paper")

__all__ = ["BACKENDS", "ENCODINGS", "Outcome", "OutcomeStatus", "Problem", "Use", "solve"]


def solve(
    problem: Problem,
    *,
    encoding: str = "linear",
    optimistic: bool = False,
    time_limit_s: float = 600.0,
    fewest_open: bool = False,
    solver: str = "sat",
    guide_slack: int = 0,
) -> Outcome:
    """Find a shortest plan of 1..problem.horizon steps.

    Args:
        problem: the planning problem.
        encoding: ``linear`` or ``paper``.
        optimistic: undetermined atom values may take either value (a relaxation of every
            refinement of the cells); the outcome lists which of them the plan used.
        time_limit_s: wall-clock budget; on expiry the status is ``unknown``.
        fewest_open: optimistic ``linear`` solves return, among the shortest plans, one
            with the fewest one-robot literals assumed (the refinement then goes where a
            plan is closest to real); ignored by the ``paper`` encoding.
        solver: the ``linear`` encoding's back end, ``sat`` (CaDiCaL) or ``z3``.
        guide_slack: with ``fewest_open``, also search plans up to this many steps longer and
            return the one assuming the fewest literals (``horizon_tried`` stays the shortest
            length; planner.smt.linear).
    """
    if encoding == "linear":
        return solve_linear(
            problem,
            optimistic=optimistic,
            time_limit_s=time_limit_s,
            fewest_open=fewest_open,
            solver=solver,
            guide_slack=guide_slack,
        )
    if encoding == "paper":
        return solve_paper(problem, optimistic=optimistic, time_limit_s=time_limit_s)
    raise ValueError(f"encoding must be one of {ENCODINGS}, got {encoding!r}")
