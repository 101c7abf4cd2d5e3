"""A small reduced ordered BDD manager for monotone obligation states.

Nodes are ints: 0 is false, 1 is true, every other node is ``(var, lo, hi)`` with ``lo != hi``
and variables increasing from the root down (ROBDD), so equal functions are equal ints. The
monitor only builds monotone functions (positive combinations of variables), where every node
has ``lo <= hi`` (as functions) and ``f = lo | (var & hi)``; :meth:`Bdd.expand` relies on that.
"""

from __future__ import annotations

__all__ = ["FALSE", "TRUE", "Bdd"]

FALSE = 0
TRUE = 1


class Bdd:
    """Unique table and operation caches (mutable state of one automaton).

    Args:
        cache_limit: the and/or caches are cleared when they exceed this many entries (the
            unique table is never cleared: states refer to its nodes).
    """

    def __init__(self, *, cache_limit: int = 1_000_000) -> None:
        self.nodes: list[tuple[int, int, int]] = [(-1, 0, 0), (-1, 1, 1)]
        self._unique: dict[tuple[int, int, int], int] = {}
        self._and: dict[tuple[int, int], int] = {}
        self._or: dict[tuple[int, int], int] = {}
        self._limit = cache_limit

    def node(self, var: int, lo: int, hi: int) -> int:
        if lo == hi:
            return lo
        key = (var, lo, hi)
        found = self._unique.get(key)
        if found is None:
            found = self._unique[key] = len(self.nodes)
            self.nodes.append(key)
        return found

    def var(self, v: int) -> int:
        return self.node(v, FALSE, TRUE)

    def conj(self, a: int, b: int) -> int:
        if a == FALSE or b == FALSE:
            return FALSE
        if a in (TRUE, b):
            return b
        if b == TRUE:
            return a
        if a > b:
            a, b = b, a
        got = self._and.get((a, b))
        if got is not None:
            return got
        va, la, ha = self.nodes[a]
        vb, lb, hb = self.nodes[b]
        if va == vb:
            out = self.node(va, self.conj(la, lb), self.conj(ha, hb))
        elif va < vb:
            out = self.node(va, self.conj(la, b), self.conj(ha, b))
        else:
            out = self.node(vb, self.conj(a, lb), self.conj(a, hb))
        if len(self._and) > self._limit:
            self._and.clear()
        self._and[(a, b)] = out
        return out

    def disj(self, a: int, b: int) -> int:
        if a == TRUE or b == TRUE:
            return TRUE
        if a in (FALSE, b):
            return b
        if b == FALSE:
            return a
        if a > b:
            a, b = b, a
        got = self._or.get((a, b))
        if got is not None:
            return got
        va, la, ha = self.nodes[a]
        vb, lb, hb = self.nodes[b]
        if va == vb:
            out = self.node(va, self.disj(la, lb), self.disj(ha, hb))
        elif va < vb:
            out = self.node(va, self.disj(la, b), self.disj(ha, b))
        else:
            out = self.node(vb, self.disj(a, lb), self.disj(a, hb))
        if len(self._or) > self._limit:
            self._or.clear()
        self._or[(a, b)] = out
        return out

    def support(self, f: int) -> set[int]:
        """Variables ``f`` depends on."""
        out: set[int] = set()
        seen: set[int] = set()
        stack = [f]
        while stack:
            n = stack.pop()
            if n <= TRUE or n in seen:
                continue
            seen.add(n)
            v, lo, hi = self.nodes[n]
            out.add(v)
            stack.extend((lo, hi))
        return out

    def size(self, f: int) -> int:
        """Number of inner nodes of ``f``."""
        seen: set[int] = set()
        stack = [f]
        while stack:
            n = stack.pop()
            if n > TRUE and n not in seen:
                seen.add(n)
                stack.extend(self.nodes[n][1:])
        return len(seen)
