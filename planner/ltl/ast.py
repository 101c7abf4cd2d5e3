"""Frozen AST nodes of finite-trace LTL over visibility atoms.

Nodes are immutable, hashable and compare structurally (hash and equality are computed
without recursion and the hash is cached, so deep formulas are fine). ``str(node)`` is the canonical text,
which :func:`planner.ltl.parse` reads back to an equal node. Canonical atom text has no spaces:
``visible(x,R)``, ``in(x,R)``.

Semantics (LTLf, positions 0..n-1 of a non-empty trace):
``X f`` (strong next) holds at i iff i+1 < n and f holds at i+1; ``WX f`` (weak next) iff
i+1 >= n or f holds at i+1; ``F``/``G``/``U``/``R``/``W`` range over positions i..n-1.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

ATOM_PREDICATES = ("visible", "in")


class Formula:
    """Base class of every node: structural, iterative ``==`` and cached ``hash``."""

    __slots__ = ("_hash",)
    _hash: int  # cached structural hash, set on first use

    def children(self) -> tuple[Formula, ...]:
        return ()

    def _leaf_key(self) -> tuple:
        """The node's own non-formula fields (constants, atom names)."""
        return ()

    def __hash__(self) -> int:
        try:
            return self._hash
        except AttributeError:
            pass
        stack: list[Formula] = [self]
        while stack:
            node = stack[-1]
            pending = [c for c in node.children() if not hasattr(c, "_hash")]
            if pending:
                stack.extend(pending)
                continue
            stack.pop()
            if not hasattr(node, "_hash"):
                key = (type(node).__name__, node._leaf_key(), *(c._hash for c in node.children()))
                object.__setattr__(node, "_hash", hash(key))
        return self._hash

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if not isinstance(other, Formula):
            return NotImplemented
        stack: list[tuple[Formula, Formula]] = [(self, other)]
        while stack:
            a, b = stack.pop()
            if a is b:
                continue
            if type(a) is not type(b) or hash(a) != hash(b) or a._leaf_key() != b._leaf_key():
                return False
            stack.extend(zip(a.children(), b.children()))
        return True

    def __ne__(self, other: object) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq


@dataclass(frozen=True, slots=True, eq=False)
class Const(Formula):
    """``true`` or ``false``."""

    value: bool

    def _leaf_key(self) -> tuple:
        return (self.value,)

    def __str__(self) -> str:
        return "true" if self.value else "false"


@dataclass(frozen=True, slots=True, eq=False)
class Atom(Formula):
    """``visible(a, b)`` (a robot, b robot or region) or ``in(a, R)`` (robot a in region R)."""

    pred: Literal["visible", "in"]
    a: str
    b: str

    def _leaf_key(self) -> tuple:
        return (self.pred, self.a, self.b)

    def __str__(self) -> str:
        return f"{self.pred}({self.a},{self.b})"


@dataclass(frozen=True, slots=True, eq=False)
class Not(Formula):
    """Negation ``!``."""

    arg: Formula

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)

    def __str__(self) -> str:
        return to_text(self)


@dataclass(frozen=True, slots=True, eq=False)
class _Unary(Formula):
    arg: Formula
    op = ""

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)

    def __str__(self) -> str:
        return to_text(self)


@dataclass(frozen=True, slots=True, eq=False)
class Next(_Unary):
    """Strong next ``X``: false at the last position."""

    op = "X"


@dataclass(frozen=True, slots=True, eq=False)
class WeakNext(_Unary):
    """Weak next ``WX``: true at the last position."""

    op = "WX"


@dataclass(frozen=True, slots=True, eq=False)
class Eventually(_Unary):
    """``F``: at some position from here to the end of the trace."""

    op = "F"


@dataclass(frozen=True, slots=True, eq=False)
class Always(_Unary):
    """``G``: at every position from here to the end of the trace."""

    op = "G"


@dataclass(frozen=True, slots=True, eq=False)
class _Binary(Formula):
    left: Formula
    right: Formula
    op = ""

    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)

    def __str__(self) -> str:
        return to_text(self)


@dataclass(frozen=True, slots=True, eq=False)
class And(_Binary):
    """Conjunction ``&``."""

    op = "&"


@dataclass(frozen=True, slots=True, eq=False)
class Or(_Binary):
    """Disjunction ``|``."""

    op = "|"


@dataclass(frozen=True, slots=True, eq=False)
class Implies(_Binary):
    """Implication ``->``."""

    op = "->"


@dataclass(frozen=True, slots=True, eq=False)
class Iff(_Binary):
    """Equivalence ``<->``."""

    op = "<->"


@dataclass(frozen=True, slots=True, eq=False)
class Until(_Binary):
    """Strong until: ``right`` must eventually hold."""

    op = "U"


@dataclass(frozen=True, slots=True, eq=False)
class Release(_Binary):
    """``left R right``: right holds up to and including the first position where left holds."""

    op = "R"


@dataclass(frozen=True, slots=True, eq=False)
class WeakUntil(_Binary):
    """``left W right`` = ``(left U right) | G left``."""

    op = "W"


# Binding strength of each operator (higher binds tighter) and whether it groups to the right.
# The parser uses the same table: <-> < -> < | < & < U R W < unary < atoms and constants.
_PREC: dict[type, tuple[int, bool]] = {
    Iff: (1, True),
    Implies: (2, True),
    Or: (3, False),
    And: (4, False),
    Until: (5, True),
    Release: (5, True),
    WeakUntil: (5, True),
}
_UNARY_PREC = 6


def _prec(f: Formula) -> int:
    if isinstance(f, _Binary):
        return _PREC[type(f)][0]
    if isinstance(f, Not | _Unary):
        return _UNARY_PREC
    return _UNARY_PREC + 1


def to_text(f: Formula) -> str:
    """Canonical text of ``f`` with the fewest parentheses that still parse back to ``f``.

    ``And`` and ``Or`` group to the left, ``U R W -> <->`` to the right, exactly as the parser
    reads them, so ``parse(to_text(f)) == f`` for every tree (iterative, so deep trees work).
    """
    # Explicit stack of (node, needs_parentheses) / literal strings, to avoid deep recursion.
    out: list[str] = []
    stack: list[tuple[Formula, bool] | str] = [(f, False)]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
            continue
        node, paren = item
        if paren:
            stack.append(")")
        if isinstance(node, _Binary):
            prec, right_assoc = _PREC[type(node)]
            lp, rp = _prec(node.left), _prec(node.right)
            left_paren = lp < prec or (lp == prec and right_assoc)
            right_paren = rp < prec or (rp == prec and not right_assoc)
            stack.append((node.right, right_paren))
            stack.append(f" {node.op} ")
            stack.append((node.left, left_paren))
        elif isinstance(node, Not):
            stack.append((node.arg, _prec(node.arg) < _UNARY_PREC))
            stack.append("!")
        elif isinstance(node, _Unary):
            stack.append((node.arg, _prec(node.arg) < _UNARY_PREC))
            stack.append(f"{node.op} ")
        elif isinstance(node, Const | Atom):
            stack.append(node.__str__())
        else:  # pragma: no cover - every node class is handled above
            raise TypeError(f"not a formula node: {node!r}")
        if paren:
            stack.append("(")
    return "".join(out)


def atoms(f: Formula) -> frozenset[Atom]:
    """Every atom occurring in ``f``."""
    out: set[Atom] = set()
    stack = [f]
    while stack:
        node = stack.pop()
        if isinstance(node, Atom):
            out.add(node)
        stack.extend(node.children())
    return frozenset(out)


def subformulas(f: Formula) -> list[Formula]:
    """Distinct subformulas of ``f``, children before parents (post-order, deduplicated).

    Iterative, so very deep formulas (long chains of ``X``) do not hit the recursion limit.
    """
    seen: set[Formula] = set()
    order: list[Formula] = []
    stack: list[tuple[Formula, bool]] = [(f, False)]
    while stack:
        node, expanded = stack.pop()
        if node in seen:
            continue
        if expanded:
            seen.add(node)
            order.append(node)
            continue
        stack.append((node, True))
        stack.extend((child, False) for child in reversed(node.children()) if child not in seen)
    return order
