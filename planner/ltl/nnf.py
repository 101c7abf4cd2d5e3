"""Negation normal form: the definition of what a formula means.

``nnf(f)`` pushes every ``!`` down to the atoms and removes ``->``, ``<->`` and ``W``:

=====================  =========================
``!X a``               ``WX !a``
``!WX a``              ``X !a``
``!F a`` / ``!G a``    ``G !a`` / ``F !a``
``!(a U b)``           ``!a R !b``
``!(a R b)``           ``!a U !b``
``a W b``              ``b R (a | b)``
``!(a W b)``           ``!b U (!a & !b)``
``a -> b``             ``!a | b``
``a <-> b``            ``(a & b) | (!a & !b)``
=====================  =========================

and simplifies lightly: constants are folded (``a & true = a``, ``F false = false``,
``true U b = F b``, ``false R b = G b``, ...), ``!!a = a``, ``a & a = a``, ``F F a = F a``,
``G G a = G a``, and ``p & !p = false`` for a literal p (an atom is never both true and false).
The result contains only ``Const``, ``Atom``, ``Not(Atom)``, ``And``, ``Or``, ``Next``,
``WeakNext``, ``Eventually``, ``Always``, ``Until`` and ``Release``.

Three-valued atoms get their meaning here: a positive literal holds when the atom is true, a
negative literal when it is false, and an atom that is neither satisfies neither literal.
"""

from __future__ import annotations

from collections.abc import Collection

from planner.ltl.ast import (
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
    subformulas,
)

__all__ = ["NNF_TYPES", "assume_false", "is_nnf", "nnf"]

TRUE = Const(True)
FALSE = Const(False)
NNF_TYPES = (Const, Atom, Not, And, Or, Next, WeakNext, Eventually, Always, Until, Release)


def is_nnf(f: Formula) -> bool:
    """Whether ``f`` uses only NNF node types and negates only atoms."""
    for node in subformulas(f):
        if not isinstance(node, NNF_TYPES):
            return False
        if isinstance(node, Not) and not isinstance(node.arg, Atom):
            return False
    return True


def _complementary(a: Formula, b: Formula) -> bool:
    return (isinstance(a, Not) and a.arg == b and isinstance(b, Atom)) or (
        isinstance(b, Not) and b.arg == a and isinstance(a, Atom)
    )


def mk_and(a: Formula, b: Formula) -> Formula:
    if a == FALSE or b == FALSE or _complementary(a, b):
        return FALSE
    if a == TRUE:
        return b
    if b == TRUE or a == b:
        return a
    return And(a, b)


def mk_or(a: Formula, b: Formula) -> Formula:
    if a == TRUE or b == TRUE:
        return TRUE
    if a == FALSE:
        return b
    if b == FALSE or a == b:
        return a
    return Or(a, b)


def mk_next(a: Formula) -> Formula:
    return FALSE if a == FALSE else Next(a)  # X true is "not the last step": kept


def mk_weak_next(a: Formula) -> Formula:
    return TRUE if a == TRUE else WeakNext(a)  # WX false is "the last step": kept


def mk_eventually(a: Formula) -> Formula:
    if isinstance(a, Const | Eventually):
        return a
    return Eventually(a)


def mk_always(a: Formula) -> Formula:
    if isinstance(a, Const | Always):
        return a
    return Always(a)


def mk_until(a: Formula, b: Formula) -> Formula:
    if isinstance(b, Const) or a in (FALSE, b):
        return b
    if a == TRUE:
        return mk_eventually(b)
    return Until(a, b)


def mk_release(a: Formula, b: Formula) -> Formula:
    if isinstance(b, Const) or a in (TRUE, b):
        return b
    if a == FALSE:
        return mk_always(b)
    return Release(a, b)


def nnf(f: Formula) -> Formula:
    """Negation normal form of ``f`` (see the module docstring), lightly simplified.

    Shared subformulas stay shared, so the cost is linear in the number of distinct
    subformulas (``<->`` doubles its operands' occurrences but not their number).
    """
    pos: dict[Formula, Formula] = {}
    neg: dict[Formula, Formula] = {}
    for node in subformulas(f):
        if isinstance(node, Const):
            pos[node], neg[node] = node, Const(not node.value)
        elif isinstance(node, Atom):
            pos[node], neg[node] = node, Not(node)
        elif isinstance(node, Not):
            pos[node], neg[node] = neg[node.arg], pos[node.arg]
        elif isinstance(node, Next | WeakNext | Eventually | Always):
            p, n = pos[node.arg], neg[node.arg]
            if isinstance(node, Next):
                pos[node], neg[node] = mk_next(p), mk_weak_next(n)
            elif isinstance(node, WeakNext):
                pos[node], neg[node] = mk_weak_next(p), mk_next(n)
            elif isinstance(node, Eventually):
                pos[node], neg[node] = mk_eventually(p), mk_always(n)
            else:
                pos[node], neg[node] = mk_always(p), mk_eventually(n)
        else:
            pa, na = pos[node.left], neg[node.left]  # type: ignore[attr-defined]
            pb, nb = pos[node.right], neg[node.right]  # type: ignore[attr-defined]
            if isinstance(node, And):
                pos[node], neg[node] = mk_and(pa, pb), mk_or(na, nb)
            elif isinstance(node, Or):
                pos[node], neg[node] = mk_or(pa, pb), mk_and(na, nb)
            elif isinstance(node, Implies):
                pos[node], neg[node] = mk_or(na, pb), mk_and(pa, nb)
            elif isinstance(node, Iff):
                pos[node] = mk_or(mk_and(pa, pb), mk_and(na, nb))
                neg[node] = mk_or(mk_and(pa, nb), mk_and(na, pb))
            elif isinstance(node, Until):
                pos[node], neg[node] = mk_until(pa, pb), mk_release(na, nb)
            elif isinstance(node, Release):
                pos[node], neg[node] = mk_release(pa, pb), mk_until(na, nb)
            elif isinstance(node, WeakUntil):
                pos[node] = mk_release(pb, mk_or(pa, pb))
                neg[node] = mk_until(nb, mk_and(na, nb))
            else:
                raise TypeError(f"not a formula node: {node!r}")
    return pos[f]


def assume_false(f: Formula, literals: Collection[tuple[Atom, bool]]) -> Formula:
    """The NNF formula ``f`` with the given literals (atom, positive) replaced by false.

    Exact on every trace where those literals never hold; simplified with the same rules as
    :func:`nnf`, so a formula that no such trace satisfies often becomes ``false`` (not always:
    the simplification is light).
    """
    gone = set(literals)
    out: dict[Formula, Formula] = {}
    for node in subformulas(f):
        if isinstance(node, Atom):
            out[node] = FALSE if (node, True) in gone else node
        elif isinstance(node, Not):
            if not isinstance(node.arg, Atom):
                raise ValueError(f"formula is not in NNF: {node}")
            out[node] = FALSE if (node.arg, False) in gone else node
        elif isinstance(node, Const):
            out[node] = node
        elif isinstance(node, Next):
            out[node] = mk_next(out[node.arg])
        elif isinstance(node, WeakNext):
            out[node] = mk_weak_next(out[node.arg])
        elif isinstance(node, Eventually):
            out[node] = mk_eventually(out[node.arg])
        elif isinstance(node, Always):
            out[node] = mk_always(out[node.arg])
        elif isinstance(node, And):
            out[node] = mk_and(out[node.left], out[node.right])
        elif isinstance(node, Or):
            out[node] = mk_or(out[node.left], out[node.right])
        elif isinstance(node, Until):
            out[node] = mk_until(out[node.left], out[node.right])
        elif isinstance(node, Release):
            out[node] = mk_release(out[node.left], out[node.right])
        else:
            raise ValueError(f"not an NNF node: {node!r}")
    return out[f]
