"""Atom values per cell and cell pair for an encoder, cached, with the optimistic 'open' test."""

from __future__ import annotations

from planner.ltl.ast import Atom
from planner.smt.problem import Literal, Problem, Value, literal_truth


class Values:
    """Atom values per cell / cell pair, cached, with the optimistic 'open' test."""

    def __init__(self, problem: Problem, optimistic: bool, dist: dict[str, dict[int, int]]):
        self.p = problem
        self.optimistic = optimistic
        self.single: dict[tuple[Atom, int], Value] = {}
        self.pairs: dict[Atom, dict[tuple[int, int], Value]] = {}
        self.classes: dict[Literal, dict[int, int]] = {}  # cells_for: 0 none, 1 holds, 2 open
        self.dist = dist

    def value(self, atom: Atom, c: int) -> Value:
        key = (atom, c)
        if key not in self.single:
            self.single[key] = self.p.atom_value(atom, {atom.a: c})
        return self.single[key]

    def is_open(self, atom: Atom, positive: bool, cells: dict[str, int]) -> bool:
        """An undetermined literal refinement may still make true (optimistic only)."""
        return self.optimistic and self.p.is_open(atom, positive, cells)

    def cells_for(self, L: Literal, layer: list[int]) -> list[tuple[int, bool]]:
        """The cells of ``layer`` (in its order) where the one-robot literal holds (True) or
        is open (False); the others cannot support it. Classified once per cell: layers
        grow by BFS distance, so a cell is classified at the first step that reaches it.
        """
        atom, positive = L
        cls = self.classes.setdefault(L, {})
        out = []
        for c in layer:
            kind = cls.get(c)
            if kind is None:
                val = self.value(atom, c)
                if literal_truth(val, positive):
                    kind = 1
                elif val is None and self.is_open(atom, positive, {atom.a: c}):
                    kind = 2
                else:
                    kind = 0
                cls[c] = kind
            if kind:
                out.append((c, kind == 1))
        return out

    def pair_map(self, atom: Atom) -> dict[tuple[int, int], Value]:
        if atom not in self.pairs:
            self.pairs[atom] = self.p.pair_table(atom, self.dist)
        return self.pairs[atom]
