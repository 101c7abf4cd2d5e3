"""Hash-consed positive Boolean expressions over literals and next-markers.

The one-step expansions of :mod:`planner.ltl.automaton` are built from literals (atom id,
polarity), markers ``X[h]`` / ``WX[h]`` (strong / weak next of subformula h) and flattened
AND / OR nodes. Every expression is an int; equal expressions are the same int, so caches
keyed by expression are exact.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

# Expression kinds (children by id): constants, literal, strong / weak next-marker, AND, OR.
E_T, E_F, E_LIT, E_XM, E_WXM, E_AND, E_OR = range(7)


class Expressions:
    """The expression store: :meth:`lit`, :meth:`conj`, :meth:`disj` and markers by kind.

    Attributes:
        TRUE, FALSE: the constant expressions.
    """

    def __init__(self) -> None:
        self._kind: list[int] = []
        self._data: list[Any] = []  # per kind: None, (atom, positive), node id, child ids
        self._index: dict[tuple[int, object], int] = {}
        self._pure: list[bool] = []  # per expression: no markers inside (propositional)
        self.TRUE = self._mk(E_T, None)
        self.FALSE = self._mk(E_F, None)
        self._lits: dict[int, frozenset[tuple[int, bool]]] = {}

    def _mk(self, kind: int, data: Any) -> int:
        key = (kind, data)
        found = self._index.get(key)
        if found is None:
            found = len(self._kind)
            self._kind.append(kind)
            self._data.append(data)
            self._index[key] = found
            if kind in (E_AND, E_OR):
                self._pure.append(all(self._pure[c] for c in data))
            else:
                self._pure.append(kind not in (E_XM, E_WXM))
        return found

    def lit(self, atom: int, positive: bool) -> int:
        return self._mk(E_LIT, (atom, positive))

    def conj(self, parts: Iterable[int]) -> int:
        flat: set[int] = set()
        for p in parts:
            k = self._kind[p]
            if k == E_F:
                return self.FALSE
            if k == E_T:
                continue
            if k == E_AND:
                flat.update(self._data[p])
            else:
                flat.add(p)
        for p in flat:  # a literal and its complement cannot both hold at one step
            if self._kind[p] == E_LIT:
                atom, positive = self._data[p]
                if self._index.get((E_LIT, (atom, not positive))) in flat:
                    return self.FALSE
        if not flat:
            return self.TRUE
        if len(flat) == 1:
            return next(iter(flat))
        return self._mk(E_AND, frozenset(flat))

    def disj(self, parts: Iterable[int]) -> int:
        flat: set[int] = set()
        for p in parts:
            k = self._kind[p]
            if k == E_T:
                return self.TRUE
            if k == E_F:
                continue
            if k == E_OR:
                flat.update(self._data[p])
            else:
                flat.add(p)
        if not flat:
            return self.FALSE
        if len(flat) == 1:
            return next(iter(flat))
        return self._mk(E_OR, frozenset(flat))

    def lits(self, e: int) -> frozenset[tuple[int, bool]]:
        """Literals (atom id, positive) occurring in ``e`` outside markers."""
        found = self._lits.get(e)
        if found is None:
            k = self._kind[e]
            if k == E_LIT:
                found = frozenset({self._data[e]})
            elif k in (E_AND, E_OR):
                found = frozenset().union(*(self.lits(c) for c in self._data[e]))
            else:
                found = frozenset()
            self._lits[e] = found
        return found

    def _prop(self, e: int, value: Callable[[int, bool], bool]) -> bool:
        k = self._kind[e]
        if k == E_LIT:
            return value(*self._data[e])
        if k == E_AND:
            return all(self._prop(c, value) for c in self._data[e])
        if k == E_OR:
            return any(self._prop(c, value) for c in self._data[e])
        return k == E_T
