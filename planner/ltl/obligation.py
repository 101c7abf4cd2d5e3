"""The formula still to satisfy after a partial trace: finite-trace progression as a formula.

The monitor's automaton state (:class:`planner.ltl.automaton.Automaton`) *is* the obligation
on the rest of the trace: a monotone Boolean combination of markers, each marker an NNF
subformula h read as "the remaining (non-empty) trace satisfies h". :func:`state_formula`
writes a state back as a formula (``f = lo | (h & hi)`` for every BDD node), so for every
trace u and every non-empty continuation v::

    evaluate(f, u + v) == evaluate(progress(f, u), v)

(``tests/planner/test_obligation.py`` checks it against :func:`planner.ltl.evaluate` and the
independent ``flloat`` library). ``parkrangers run`` replans for this formula from the drones'
positions (``planner.replan``).

>>> from planner.ltl.parser import parse
>>> from planner.ltl.ast import to_text
>>> f = parse("in(x,A) U in(x,B)")
>>> to_text(progress(f, [{"in(x,A)": True, "in(x,B)": False}]))
'in(x,A) U in(x,B)'
>>> to_text(progress(parse("X in(x,B) & F in(x,C)"), [{"in(x,B)": False, "in(x,C)": False}]))
'in(x,B) & F in(x,C)'
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from planner.ltl.ast import Const, Formula
from planner.ltl.automaton import Automaton, State
from planner.ltl.monitor import Monitor, Verdict
from planner.ltl.nnf import mk_and, mk_or

__all__ = ["obligation", "progress", "state_formula"]


def state_formula(automaton: Automaton, state: State) -> Formula:
    """The obligation ``state`` of ``automaton`` as an NNF formula (``true`` / ``false`` for
    the constant states).
    """
    nodes = automaton.bdd.nodes
    done: dict[int, Formula] = {0: Const(False), 1: Const(True)}

    def walk(n: int) -> Formula:
        got = done.get(n)
        if got is None:
            h, lo, hi = nodes[n]
            got = done[n] = mk_or(walk(lo), mk_and(automaton.nodes[h], walk(hi)))
        return got

    return walk(state)


def obligation(monitor: Monitor) -> Formula:
    """What the rest of the trace must satisfy after the ticks ``monitor`` has read (the
    formula itself before the first tick).
    """
    if monitor.ticks == 0:
        return monitor.nnf
    if monitor.verdict is not Verdict.INCONCLUSIVE:  # permanent: the state stopped moving
        return Const(monitor.verdict is Verdict.SATISFIED)
    return state_formula(monitor.automaton, monitor.state)


def progress(f: Formula, trace: Sequence[Mapping[str, bool | None]]) -> Formula:
    """``f`` progressed through ``trace`` (module docstring): the obligation on what follows."""
    m = Monitor(f)
    for obs in trace:
        m.step(obs)
    return obligation(m)
