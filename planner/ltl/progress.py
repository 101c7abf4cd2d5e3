"""How far a monitored trace is from satisfying its formula, read off the automaton.

Used by the reinforcement-learning reward and observation of :mod:`envs` (docs/running.md,
"Rewards"); nothing here looks at geometry: every atom may take any value at every tick.

* :func:`acceptance_distance`: the fewest further ticks after which the trace can satisfy the
  formula -- 0 when the trace read so far already does (``Monitor.presumably``), infinity
  when no continuation can (a rejecting sink: the verdict is VIOLATED or the obligation is
  unsatisfiable), else the length of the shortest satisfying continuation
  (``Automaton.satisfiable`` searches breadth first, so its witness is a shortest one).
* :func:`potential`: ``-distance / (1 + distance)``: 0 when accepting, -1/2 one tick away,
  -1 in a rejecting sink.
* :func:`reachable_states`: the automaton states reachable from the initial one, in a fixed
  breadth-first order (an index for a one-hot encoding), when there are few enough.

>>> from planner.ltl.parser import parse
>>> from planner.ltl.monitor import Monitor
>>> m = Monitor(parse("F (in(x,A) & X in(x,B))"))
>>> _ = m.step({"in(x,A)": False, "in(x,B)": False}); acceptance_distance(m)
2
>>> _ = m.step({"in(x,A)": True, "in(x,B)": False}); acceptance_distance(m), potential(m)
(1, -0.5)
>>> _ = m.step({"in(x,A)": False, "in(x,B)": True}); acceptance_distance(m), potential(m)
(0, 0.0)
>>> len(reachable_states(m.automaton))
3
"""

from __future__ import annotations

import math
from collections import deque

from planner.ltl.automaton import Automaton, State
from planner.ltl.monitor import Monitor, Verdict

__all__ = ["acceptance_distance", "potential", "reachable_states"]


def acceptance_distance(monitor: Monitor) -> float | None:
    """Fewest further ticks to a satisfying trace: 0, a positive int, ``math.inf`` (rejecting
    sink), or None when the satisfiability search ran out of budget (unknown).
    """
    if monitor.verdict is Verdict.SATISFIED or (monitor.ticks and monitor.presumably):
        return 0
    if monitor.verdict is Verdict.VIOLATED:
        return math.inf
    ok, witness = monitor.automaton.satisfiable(monitor.state)
    if ok is None:
        return None
    return len(witness) if ok else math.inf


def potential(monitor: Monitor) -> float | None:
    """``-d / (1 + d)`` in [-1, 0] for ``d = acceptance_distance`` (-1 when d is infinite), or
    None when the distance is unknown.
    """
    d = acceptance_distance(monitor)
    if d is None:
        return None
    if math.isinf(d):
        return -1.0
    return -d / (1.0 + d) if d else 0.0


def reachable_states(
    automaton: Automaton, *, limit: int = 64, budget: int = 200_000
) -> tuple[State, ...] | None:
    """The states reachable from ``automaton.initial`` (itself first), breadth first, or None
    when there are more than ``limit`` or the enumeration spends more than ``budget`` units.
    """
    order = [automaton.initial]
    index = {automaton.initial}
    queue = deque(order)
    spent = 0
    while queue:
        nxt = automaton.successors(queue.popleft(), budget=budget - spent)
        if nxt is None:
            return None
        spent += len(nxt) + 1
        for s in sorted(nxt):  # BDD node ids: a fixed order for a given formula
            if s not in index:
                if len(order) >= limit:
                    return None
                index.add(s)
                order.append(s)
                queue.append(s)
    return tuple(order)
