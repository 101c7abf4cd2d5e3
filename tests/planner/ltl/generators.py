"""Shared helpers for the LTL tests: random formulas and traces, a definitional reference
semantics, and translations to flloat's syntax.

The reference semantics ``ref_holds`` is written straight from the textbook quantifier
definitions (with the three-valued literal rule of ``docs/ltl.md``), independently of
``planner.ltl.nnf`` and of the dynamic programming in ``planner.ltl.semantics``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import cache

import numpy as np
from hypothesis import strategies as st

from planner.ltl import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Formula,
    Iff,
    Implies,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
    WeakUntil,
    atoms,
)

ATOMS = (Atom("visible", "x", "R"), Atom("visible", "x", "G"), Atom("in", "y", "R"))
KEYS = tuple(str(a) for a in ATOMS)
UNARY = (Not, Next, WeakNext, Eventually, Always)
BINARY = (And, Or, Implies, Iff, Until, Release, WeakUntil)
VALUES = (True, False, None)


# ---- random generation (seeded numpy) -----------------------------------------------------
def random_formula(rng: np.random.Generator, depth: int, atoms: Sequence[Atom] = ATOMS) -> Formula:
    """A random formula of height <= depth + 1 over every operator."""
    if depth == 0 or rng.random() < 0.15:
        if rng.random() < 0.1:
            return Const(bool(rng.integers(2)))
        return atoms[int(rng.integers(len(atoms)))]
    if rng.random() < 0.45:
        op = UNARY[int(rng.integers(len(UNARY)))]
        return op(random_formula(rng, depth - 1, atoms))
    op = BINARY[int(rng.integers(len(BINARY)))]
    return op(random_formula(rng, depth - 1, atoms), random_formula(rng, depth - 1, atoms))


def random_trace(
    rng: np.random.Generator, n: int, *, three_valued: bool = True, keys: Sequence[str] = KEYS
) -> list[dict[str, bool | None]]:
    """n observations; with ``three_valued`` some values are None and some keys are missing."""
    out = []
    for _ in range(n):
        obs: dict[str, bool | None] = {}
        for k in keys:
            r = rng.random()
            if three_valued and r < 0.1:
                continue  # missing key = False
            if three_valued and r < 0.35:
                obs[k] = None
            else:
                obs[k] = bool(rng.integers(2))
        out.append(obs)
    return out


# ---- hypothesis strategies ----------------------------------------------------------------
NAMES = st.from_regex(r"[A-Za-z_][A-Za-z0-9_-]{0,6}", fullmatch=True)


def atoms_strategy(names: st.SearchStrategy[str] = NAMES) -> st.SearchStrategy[Atom]:
    return st.builds(Atom, st.sampled_from(("visible", "in")), names, names)


def formulas(leaves: st.SearchStrategy[Formula] | None = None, max_leaves: int = 12):
    """Formulas over every node type; default leaves are the three test atoms and constants."""
    if leaves is None:
        leaves = st.one_of(st.sampled_from(ATOMS), st.builds(Const, st.booleans()))
    return st.recursive(
        leaves,
        lambda sub: st.one_of(
            st.builds(lambda op, a: op(a), st.sampled_from(UNARY), sub),
            st.builds(lambda op, a, b: op(a, b), st.sampled_from(BINARY), sub, sub),
        ),
        max_leaves=max_leaves,
    )


def traces(min_size: int = 1, max_size: int = 6):
    obs = st.fixed_dictionaries({}, optional={k: st.sampled_from(VALUES) for k in KEYS})
    return st.lists(obs, min_size=min_size, max_size=max_size)


# ---- reference semantics ------------------------------------------------------------------
def ref_holds(f: Formula, trace: Sequence[Mapping[str, bool | None]], i: int = 0) -> bool:
    """Definitional LTLf semantics of ``f`` at position i (``sat(g, j, False)``: does !g hold)."""
    n = len(trace)
    assert n > 0

    @cache
    def sat(g: Formula, j: int, pos: bool) -> bool:
        if isinstance(g, Const):
            return g.value == pos
        if isinstance(g, Atom):
            v = trace[j].get(str(g), False)
            return v is True if pos else v is False
        if isinstance(g, Not):
            return sat(g.arg, j, not pos)
        if isinstance(g, And | Or):
            conj = isinstance(g, And) == pos  # !(a & b) = !a | !b
            parts = (sat(g.left, j, pos), sat(g.right, j, pos))
            return all(parts) if conj else any(parts)
        if isinstance(g, Implies):
            return (
                (sat(g.left, j, False) or sat(g.right, j, True))
                if pos
                else (sat(g.left, j, True) and sat(g.right, j, False))
            )
        if isinstance(g, Iff):
            same = (sat(g.left, j, True) and sat(g.right, j, True)) or (
                sat(g.left, j, False) and sat(g.right, j, False)
            )
            differ = (sat(g.left, j, True) and sat(g.right, j, False)) or (
                sat(g.left, j, False) and sat(g.right, j, True)
            )
            return same if pos else differ
        if isinstance(g, Next):  # strong: needs a next position; its negation is weak
            return (
                (j + 1 < n and sat(g.arg, j + 1, True))
                if pos
                else (j + 1 >= n or sat(g.arg, j + 1, False))
            )
        if isinstance(g, WeakNext):
            return (
                (j + 1 >= n or sat(g.arg, j + 1, True))
                if pos
                else (j + 1 < n and sat(g.arg, j + 1, False))
            )
        if isinstance(g, Eventually):
            if pos:
                return any(sat(g.arg, k, True) for k in range(j, n))
            return all(sat(g.arg, k, False) for k in range(j, n))
        if isinstance(g, Always):
            if pos:
                return all(sat(g.arg, k, True) for k in range(j, n))
            return any(sat(g.arg, k, False) for k in range(j, n))
        if isinstance(g, Until | Release | WeakUntil):
            a, b = g.left, g.right
            until_ab = any(
                sat(b, k, True) and all(sat(a, m, True) for m in range(j, k)) for k in range(j, n)
            )
            if isinstance(g, Until):
                if pos:
                    return until_ab
                # !(a U b): every k has !b or an earlier !a
                return all(
                    sat(b, k, False) or any(sat(a, m, False) for m in range(j, k))
                    for k in range(j, n)
                )
            if isinstance(g, Release):
                # a R b: every k has b or an earlier a
                release = all(
                    sat(b, k, True) or any(sat(a, m, True) for m in range(j, k))
                    for k in range(j, n)
                )
                if pos:
                    return release
                return any(
                    sat(b, k, False) and all(sat(a, m, False) for m in range(j, k))
                    for k in range(j, n)
                )
            # a W b = (a U b) | G a;  !(a W b) = !(a U b) & F !a
            if pos:
                return until_ab or all(sat(a, k, True) for k in range(j, n))
            not_until = all(
                sat(b, k, False) or any(sat(a, m, False) for m in range(j, k)) for k in range(j, n)
            )
            return not_until and any(sat(a, k, False) for k in range(j, n))
        raise TypeError(g)

    return sat(f, i, True)


# ---- flloat translations ------------------------------------------------------------------
def flloat_text(f: Formula, name: Mapping[Formula, str]) -> str:
    """Fully parenthesised flloat text; ``name`` maps each leaf (atom or literal) to a flloat
    atom. ``W`` is rewritten as ``(a U b) | G a``; everything else is flloat's own operator."""
    if f in name:
        return name[f]
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Not):
        return f"(!{flloat_text(f.arg, name)})"
    for cls, op in ((Next, "X"), (WeakNext, "WX"), (Eventually, "F"), (Always, "G")):
        if isinstance(f, cls):
            return f"({op} {flloat_text(f.arg, name)})"
    a, b = flloat_text(f.left, name), flloat_text(f.right, name)  # type: ignore[attr-defined]
    if isinstance(f, WeakUntil):
        return f"(({a} U {b}) | (G {a}))"
    op = {And: "&", Or: "|", Implies: "->", Iff: "<->", Until: "U", Release: "R"}[type(f)]
    return f"({a} {op} {b})"


def fit(f: Formula, trace: Sequence[Mapping[str, bool | None]]) -> list[dict[str, bool | None]]:
    """The trace keyed by exactly ``f``'s atoms, as ``evaluate`` and ``Monitor`` require: keys
    of other atoms dropped, a missing atom written out as False (how these traces are drawn).
    """
    keys = sorted({str(a) for a in atoms(f)})
    return [{k: obs.get(k, False) for k in keys} for obs in trace]
