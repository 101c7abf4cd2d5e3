"""Runtime monitor: one observation per tick, a permanent verdict as early as it is certain.

Verdicts follow LTL3 / RV-LTL over finite traces. After every tick the monitor reports

* ``SATISFIED`` (``VIOLATED``) once *every* continuation -- including stopping now -- satisfies
  (violates) the formula, where every atom may be True, False or None at every future tick;
  the verdict is permanent and ``decided_at`` is the 0-based tick that made it certain;
* otherwise ``INCONCLUSIVE``, with ``presumably`` the value the formula would have if the trace
  ended now (exactly ``evaluate`` on the ticks so far).

``finish()`` closes the trace and returns its final verdict, equal to ``evaluate`` on the whole
trace. The engine is :class:`planner.ltl.automaton.Automaton`: formula progression on
canonical obligation states with a per-(state, observation) cache, so a tick costs a dict lookup
when the relevant atoms repeat and a bounded amount of work otherwise, never growing with the
trace length. Early verdicts are exact (both "every continuation agrees" tests are decided
exactly) unless a satisfiability search exceeds ``budget``, in which case the monitor stays
INCONCLUSIVE for that obligation (sound, possibly late).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from itertools import repeat

from planner.ltl.ast import Formula, atoms
from planner.ltl.automaton import Automaton, State
from planner.ltl.keys import normalise_observation
from planner.ltl.nnf import nnf

__all__ = ["Monitor", "Verdict"]

Observation = Mapping[str, bool | None]


class Verdict(enum.StrEnum):
    """Monitor verdict (a str: ``str(v) == v.value``); SATISFIED and VIOLATED are permanent."""

    SATISFIED = "SATISFIED"
    VIOLATED = "VIOLATED"
    INCONCLUSIVE = "INCONCLUSIVE"


def _value(v: object) -> bool | None:
    """Same reading as :func:`planner.ltl.evaluate`: == True, == False, anything else neither."""
    if v is None:
        return None
    if v == True:  # noqa: E712 - numpy booleans and 1/0 compare equal
        return True
    if v == False:  # noqa: E712
        return False
    return None


class Monitor:
    """Incremental LTLf monitor of one formula.

    Args:
        f: the formula (any form; monitored through its NNF).
        budget: work limit of one satisfiability search (see the module docstring).
        cache_size: number of (state, observation) transitions kept; the cache is cleared when
            full, so memory stays bounded on long noisy runs.

    Attributes:
        verdict: the current verdict. decided_at: tick of a permanent verdict (after
            ``finish()`` also the last tick when the verdict was only decided then).
        presumably: value of the formula on the ticks so far (False before the first tick).
        ticks: number of observations read.
        transitions: automaton steps computed, i.e. ticks whose (state, observation) was not
            cached; with :attr:`work`, a machine-independent measure of the monitor's cost.

    >>> from planner.ltl.parser import parse
    >>> m = Monitor(parse("G !visible(x,R) & F visible(x,G)"))
    >>> m.step({"visible(x,R)": False, "visible(x,G)": None})
    <Verdict.INCONCLUSIVE: 'INCONCLUSIVE'>
    >>> m.step({"visible(x, R)": None, "visible(x, G)": None}), m.decided_at
    (<Verdict.VIOLATED: 'VIOLATED'>, 1)
    """

    def __init__(self, f: Formula, *, budget: int = 200_000, cache_size: int = 65_536) -> None:
        self.formula = f
        self.nnf = nnf(f)
        self._auto = Automaton(self.nnf, budget=budget)
        self._keys = self._auto.atom_keys
        self._keyset = frozenset(str(a) for a in atoms(f))  # f's own: NNF may drop some
        self._state: State = self._auto.initial
        self._cache: dict[tuple[State, tuple[bool | None, ...]], tuple] = {}
        self._cache_size = cache_size
        self._reads_of: dict[State, tuple[tuple[int, ...], tuple[str, ...]]] = {}
        self._finished = False
        self._loop = False  # the last tick read left the state unchanged
        self.verdict = Verdict.INCONCLUSIVE
        self.decided_at: int | None = None
        self.presumably = False
        self.ticks = 0
        self.transitions = 0  # automaton steps computed (observations not found in the cache)

    def copy(self) -> Monitor:
        """An independent monitor in the same position (shares the automaton and its caches,
        which never change meaning); ``copy.deepcopy`` does the same, cheaply.
        """
        other = type(self).__new__(type(self))
        other.__dict__.update(self.__dict__)
        return other

    def __copy__(self) -> Monitor:
        return self.copy()

    def __deepcopy__(self, memo: dict) -> Monitor:
        return self.copy()

    @property
    def work(self) -> int:
        """Work units (expression nodes visited) spent by satisfiability searches so far."""
        return self._auto.work_done

    @property
    def states(self) -> int:
        """Size of the automaton built so far (BDD nodes over the obligation markers)."""
        return len(self._auto.bdd.nodes)

    @property
    def automaton(self) -> Automaton:
        """The progression automaton (shared by copies; see :mod:`planner.ltl.automaton`)."""
        return self._auto

    @property
    def state(self) -> State:
        """The automaton state: the obligation on the rest of the trace after the ticks read."""
        return self._state

    @property
    def atom_keys(self) -> tuple[str, ...]:
        """Canonical text of every atom the monitor reads."""
        return tuple(self._keys)

    def _reads(self, state: State) -> tuple[tuple[int, ...], tuple[str, ...]]:
        """Atom ids and texts whose values matter in ``state``."""
        found = self._reads_of.get(state)
        if found is None:
            ids = self._auto.state_atoms(state)
            found = self._reads_of[state] = (ids, tuple(self._keys[a] for a in ids))
        return found

    def _decide(self, fin: bool, nxt: State) -> Verdict:
        if fin and self._auto.valid(nxt):
            return Verdict.SATISFIED
        if not fin and self._auto.satisfiable(nxt)[0] is False:
            return Verdict.VIOLATED
        return Verdict.INCONCLUSIVE

    def step(self, obs: Observation, *, unchanged: bool = False) -> Verdict:
        """Read one tick's observation ``{atom text: True | False | None}``.

        Every atom of the formula needs a key and every key must name one (whitespace does not
        matter); otherwise :class:`~planner.core.errors.AtomKeyError` (a ``ValueError``).
        ``unchanged=True`` says ``obs`` equals the previous tick's observation (a caller that
        knows it, e.g. the environment when no atom changed): when that tick left the state
        unchanged, this one does too (the automaton is deterministic), found without a lookup.
        """
        if unchanged and self._loop and not self._finished:
            self.ticks += 1
            return self.verdict
        if self._finished:
            raise RuntimeError("Monitor.step() after finish()")
        if not isinstance(obs, Mapping):
            raise TypeError(f"observation must be a mapping, got {type(obs).__name__}")
        if obs.keys() != self._keyset:
            obs = normalise_observation(obs, self._keyset, where=f"tick {self.ticks}")
        tick = self.ticks
        self.ticks += 1
        if self.verdict is not Verdict.INCONCLUSIVE:
            return self.verdict
        ids, keys = self._reads(self._state)
        raw = tuple(map(obs.get, keys, repeat(False)))  # equal values share a cache entry
        key = (self._state, raw)
        hit = self._cache.get(key)
        if hit is None:
            self.transitions += 1
            fin, nxt = self._auto.step(self._state, dict(zip(ids, map(_value, raw))))
            hit = (fin, nxt, self._decide(fin, nxt))
            if len(self._cache) >= self._cache_size:
                self._cache.clear()
            self._cache[key] = hit
        self._loop = hit[1] == self._state  # the same observation again: the same tick
        self.presumably, self._state, decision = hit
        if decision is not Verdict.INCONCLUSIVE:
            self.verdict = decision
            self.decided_at = tick
        return self.verdict

    def finish(self) -> Verdict:
        """End the trace: SATISFIED or VIOLATED, equal to ``evaluate`` on all ticks read."""
        if self.ticks == 0:
            raise ValueError("Monitor.finish(): no tick was read (LTLf needs a non-empty trace)")
        if self.verdict is Verdict.INCONCLUSIVE:
            self.verdict = Verdict.SATISFIED if self.presumably else Verdict.VIOLATED
            self.decided_at = self.ticks - 1
        self._finished = True
        return self.verdict

    def witness(self) -> list[dict[str, bool | None]] | None:
        """A continuation that would flip ``presumably``, while the verdict is INCONCLUSIVE.

        Returns None when the verdict is permanent (no such continuation exists), before the
        first tick, after ``finish()``, or when the search ran out of budget. Atoms missing from
        a returned observation may take any value.
        """
        if self.ticks == 0 or self._finished or self.verdict is not Verdict.INCONCLUSIVE:
            return None
        if self.presumably:
            length = self._auto.invalid_witness(self._state)
            if length is None:
                return None
            return [dict.fromkeys(self._keys) for _ in range(length)]
        ok, steps = self._auto.satisfiable(self._state)
        if not ok:
            return None
        return [{self._keys[a]: v for a, v in assign.items()} for assign in steps]
