"""Frozen AST nodes of finite-trace LTL over visibility atoms.

Nodes are immutable, hashable and compare structurally. ``str(node)`` is the canonical text,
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
    """Base class of every node."""

    __slots__ = ()

    def children(self) -> tuple[Formula, ...]:
        return ()


@dataclass(frozen=True, slots=True)
class Const(Formula):
    value: bool

    def __str__(self) -> str:
        return "true" if self.value else "false"


@dataclass(frozen=True, slots=True)
class Atom(Formula):
    """``visible(a, b)`` (a robot, b robot or region) or ``in(a, R)`` (robot a in region R)."""

    pred: Literal["visible", "in"]
    a: str
    b: str

    def __str__(self) -> str:
        return f"{self.pred}({self.a},{self.b})"


@dataclass(frozen=True, slots=True)
class Not(Formula):
    arg: Formula

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)

    def __str__(self) -> str:
        return f"!{_wrap(self.arg)}"


@dataclass(frozen=True, slots=True)
class _Unary(Formula):
    arg: Formula
    op = ""

    def children(self) -> tuple[Formula, ...]:
        return (self.arg,)

    def __str__(self) -> str:
        return f"{self.op} {_wrap(self.arg)}"


@dataclass(frozen=True, slots=True)
class Next(_Unary):
    """Strong next ``X``: false at the last position."""

    op = "X"


@dataclass(frozen=True, slots=True)
class WeakNext(_Unary):
    """Weak next ``WX``: true at the last position."""

    op = "WX"


@dataclass(frozen=True, slots=True)
class Eventually(_Unary):
    op = "F"


@dataclass(frozen=True, slots=True)
class Always(_Unary):
    op = "G"


@dataclass(frozen=True, slots=True)
class _Binary(Formula):
    left: Formula
    right: Formula
    op = ""

    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)

    def __str__(self) -> str:
        return f"({self.left} {self.op} {self.right})"


@dataclass(frozen=True, slots=True)
class And(_Binary):
    op = "&"


@dataclass(frozen=True, slots=True)
class Or(_Binary):
    op = "|"


@dataclass(frozen=True, slots=True)
class Implies(_Binary):
    op = "->"


@dataclass(frozen=True, slots=True)
class Iff(_Binary):
    op = "<->"


@dataclass(frozen=True, slots=True)
class Until(_Binary):
    """Strong until: ``right`` must eventually hold."""

    op = "U"


@dataclass(frozen=True, slots=True)
class Release(_Binary):
    """``left R right``: right holds up to and including the first position where left holds."""

    op = "R"


@dataclass(frozen=True, slots=True)
class WeakUntil(_Binary):
    """``left W right`` = ``(left U right) | G left``."""

    op = "W"


def _wrap(f: Formula) -> str:
    """Text of an operand of a unary operator (binary nodes bring their own parentheses)."""
    return str(f)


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
    """Distinct subformulas of ``f``, children before parents (post-order, deduplicated)."""
    seen: set[Formula] = set()
    order: list[Formula] = []

    def visit(node: Formula) -> None:
        if node in seen:
            return
        for child in node.children():
            visit(child)
        seen.add(node)
        order.append(node)

    visit(f)
    return order
