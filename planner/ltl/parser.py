"""Parser of Spot-style finite-trace LTL over ``visible(a, b)`` and ``in(a, R)`` atoms.

Grammar, loosest binding first (``<->`` and ``->`` group to the right, ``|`` and ``&`` to the
left, ``U R W`` to the right; every unary operator binds tighter than every binary one)::

    iff      := implies ( "<->" iff )?
    implies  := or ( "->" implies )?
    or       := and ( ("|" | "||") and )*
    and      := temporal ( ("&" | "&&") temporal )*
    temporal := unary ( ("U" | "R" | "W") temporal )?
    unary    := ("!" | "X" | "WX" | "F" | "G" | "<>" | "[]") unary | primary
    primary  := "true" | "false" | "1" | "0" | atom | "(" iff ")"
    atom     := ("visible" | "in") "(" name "," name ")"
    name     := [A-Za-z_][A-Za-z0-9_-]*

Operator words are only operators outside an atom's argument list: ``visible(x, G)`` names a
region ``G``. Glued unary letters as in Spot (``GF visible(x,R)``, ``XX ...``) are accepted.
Every error is a :class:`SpecSyntaxError` with the 0-based column of the offending character.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from planner.core.errors import SpecSyntaxError
from planner.ltl.ast import (
    ATOM_PREDICATES,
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
)

__all__ = ["AtomSite", "parse", "parse_with_sites"]

_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")
_SPACE = re.compile(r"\s*")


def _skip(text: str, i: int) -> int:
    """Index of the first non-space character at or after i."""
    m = _SPACE.match(text, i)
    return m.end() if m else i


# Longest symbols first so that "<->" wins over "<>" and "&&" over "&".
_SYMBOLS = (
    ("<->", "iff"),
    ("->", "implies"),
    ("&&", "and"),
    ("||", "or"),
    ("<>", "unary"),
    ("[]", "unary"),
    ("&", "and"),
    ("|", "or"),
    ("!", "unary"),
    ("(", "lpar"),
    (")", "rpar"),
)
_UNARY_WORDS = {"X": Next, "WX": WeakNext, "F": Eventually, "G": Always}
_UNARY_SYMBOLS = {"!": Not, "<>": Eventually, "[]": Always}
_TEMPORAL = {"U": Until, "R": Release, "W": WeakUntil}
_CONSTS = {"true": True, "false": False, "1": True, "0": False}
MAX_DEPTH = 300  # deeper trees would hit Python's recursion limit in hashing and equality


def _depth(f: Formula) -> int:
    """Height of the tree (an atom has height 1), computed without recursion."""
    best, stack = 0, [(f, 1)]
    while stack:
        node, d = stack.pop()
        best = max(best, d)
        stack.extend((c, d + 1) for c in node.children())
    return best


@dataclass(frozen=True, slots=True)
class AtomSite:
    """Where an atom occurs in the source text (0-based columns)."""

    atom: Atom
    column: int  # first character of the predicate
    a_column: int  # first character of the first argument
    b_column: int  # first character of the second argument


@dataclass(frozen=True, slots=True)
class _Token:
    kind: str  # unary, temporal, and, or, implies, iff, lpar, rpar, const, atom, word, end
    text: str
    column: int
    site: AtomSite | None = None


class _Lexer:
    def __init__(self, text: str, file: str, field: str) -> None:
        self.text = text
        self.file = file
        self.field = field

    def error(self, what: str, column: int) -> SpecSyntaxError:
        return SpecSyntaxError(
            what, formula=self.text, column=column, file=self.file, field=self.field
        )

    def tokens(self) -> list[_Token]:
        text, out, i = self.text, [], 0
        while True:
            i = _skip(text, i)
            if i >= len(text):
                out.append(_Token("end", "", len(text)))
                return out
            word = _WORD.match(text, i)
            if word:
                i = self._word(word.group(), i, out)
                continue
            if text[i] in "01":
                out.append(_Token("const", text[i], i))
                i += 1
                continue
            for symbol, kind in _SYMBOLS:
                if text.startswith(symbol, i):
                    out.append(_Token(kind, symbol, i))
                    i += len(symbol)
                    break
            else:
                raise self.error(f"unknown operator or character {text[i]!r}", i)

    def _word(self, word: str, start: int, out: list[_Token]) -> int:
        end = start + len(word)
        after = _skip(self.text, end)
        if word in _CONSTS:
            out.append(_Token("const", word, start))
        elif word in _UNARY_WORDS:
            out.append(_Token("unary", word, start))
        elif word in _TEMPORAL:
            out.append(_Token("temporal", word, start))
        elif set(word) <= {"X", "F", "G"}:  # Spot's glued unary operators: GF, XXF, ...
            out.extend(_Token("unary", c, start + k) for k, c in enumerate(word))
        elif after < len(self.text) and self.text[after] == "(":
            pred = word
            for p in ATOM_PREDICATES:  # Spot-style glued prefix: "GFvisible(" = G F visible(
                head = word[: -len(p)]
                if word.endswith(p) and head and set(head) <= {"X", "F", "G"}:
                    out.extend(_Token("unary", c, start + k) for k, c in enumerate(head))
                    pred, start = p, start + len(head)
                    break
            site, end = self._atom(pred, start, after)
            out.append(_Token("atom", pred, start, site))
        else:
            out.append(_Token("word", word, start))
        return end

    def _atom(self, pred: str, start: int, lpar: int) -> tuple[AtomSite, int]:
        """Read ``pred(name, name)``; returns the site and the index after ``)``."""
        text = self.text
        if pred not in ATOM_PREDICATES:
            raise self.error(
                f"unknown predicate {pred!r}: atoms are visible(a, b) and in(a, R)", start
            )
        names: list[tuple[str, int]] = []
        i = _skip(text, lpar + 1)
        if i < len(text) and text[i] == ")":
            i += 1
        else:
            while True:
                if i >= len(text):
                    raise self.error(f"unclosed '(' of {pred}(...)", lpar)
                name = _NAME.match(text, i)
                if not name:
                    raise self.error(f"expected a name in {pred}(...), got {text[i]!r}", i)
                names.append((name.group(), i))
                i = _skip(text, name.end())
                if i >= len(text):
                    raise self.error(f"unclosed '(' of {pred}(...)", lpar)
                if text[i] == ")":
                    i += 1
                    break
                if text[i] != ",":
                    raise self.error(f"expected ',' or ')' in {pred}(...), got {text[i]!r}", i)
                i = _skip(text, i + 1)
        if len(names) != 2:
            shape = "visible(a, b)" if pred == "visible" else "in(a, R)"
            raise self.error(f"{pred} takes 2 arguments, {shape}; got {len(names)}", start)
        (a, a_col), (b, b_col) = names
        return AtomSite(Atom(pred, a, b), start, a_col, b_col), i  # type: ignore[arg-type]


class _Parser:
    def __init__(self, lexer: _Lexer) -> None:
        self.lexer = lexer
        self.toks = lexer.tokens()
        self.pos = 0
        self.sites: list[AtomSite] = []

    @property
    def tok(self) -> _Token:
        return self.toks[self.pos]

    def take(self) -> _Token:
        tok = self.toks[self.pos]
        self.pos += 1
        return tok

    def formula(self) -> Formula:
        f = self.iff()
        tok = self.tok
        if tok.kind == "rpar":
            raise self.lexer.error("unbalanced ')': no '(' to close", tok.column)
        if tok.kind == "word":
            raise self.lexer.error(f"unknown operator {tok.text!r}", tok.column)
        if tok.kind != "end":
            raise self.lexer.error(
                f"unexpected {tok.text!r} after a complete formula (missing operator?)",
                tok.column,
            )
        return f

    def iff(self) -> Formula:
        return self._right_assoc(self.implies, "iff", Iff)

    def implies(self) -> Formula:
        return self._right_assoc(self.or_, "implies", Implies)

    def or_(self) -> Formula:
        f = self.and_()
        while self.tok.kind == "or":
            self.take()
            f = Or(f, self.and_())
        return f

    def and_(self) -> Formula:
        f = self.temporal()
        while self.tok.kind == "and":
            self.take()
            f = And(f, self.temporal())
        return f

    def temporal(self) -> Formula:
        operands = [self.unary()]
        ops = []
        while self.tok.kind == "temporal":
            ops.append(_TEMPORAL[self.take().text])
            operands.append(self.unary())
        f = operands[-1]
        for op, left in zip(reversed(ops), reversed(operands[:-1])):
            f = op(left, f)
        return f

    def _right_assoc(self, operand, kind: str, cls) -> Formula:  # noqa: ANN001
        operands = [operand()]
        while self.tok.kind == kind:
            self.take()
            operands.append(operand())
        f = operands[-1]
        for left in reversed(operands[:-1]):
            f = cls(left, f)
        return f

    def unary(self) -> Formula:
        ops = []
        while self.tok.kind == "unary":
            text = self.take().text
            ops.append(_UNARY_SYMBOLS.get(text) or _UNARY_WORDS[text])
        f = self.primary()
        for op in reversed(ops):
            f = op(f)
        return f

    def primary(self) -> Formula:
        tok = self.take()
        if tok.kind == "const":
            return Const(_CONSTS[tok.text])
        if tok.kind == "atom":
            assert tok.site is not None
            self.sites.append(tok.site)
            return tok.site.atom
        if tok.kind == "lpar":
            f = self.iff()
            if self.tok.kind != "rpar":
                if self.tok.kind == "end":
                    raise self.lexer.error("unbalanced '(': missing ')'", tok.column)
                bad = self.tok
                what = "operator" if bad.kind == "word" else "token"
                raise self.lexer.error(
                    f"unexpected {what} {bad.text!r} (expected ')' or an operator)", bad.column
                )
            self.take()
            return f
        if tok.kind == "end":
            if not self.lexer.text.strip():
                raise self.lexer.error("empty formula", tok.column)
            raise self.lexer.error("formula ends where an operand is expected", tok.column)
        if tok.kind == "word":
            raise self.lexer.error(
                f"unexpected name {tok.text!r}: atoms are written visible(a, b) or in(a, R)",
                tok.column,
            )
        if tok.kind == "rpar":
            raise self.lexer.error("unexpected ')': an operand is missing", tok.column)
        raise self.lexer.error(f"operator {tok.text!r} is missing its left operand", tok.column)


def parse_with_sites(
    text: str, *, file: str = "", field: str = ""
) -> tuple[Formula, tuple[AtomSite, ...]]:
    """Parse ``text`` and also return every atom occurrence in source order with its columns."""
    if not isinstance(text, str):
        raise TypeError(f"formula must be a str, got {type(text).__name__}")
    parser = _Parser(_Lexer(text, file, field))
    try:
        f = parser.formula()
    except RecursionError:
        f = None
    if f is None or _depth(f) > MAX_DEPTH:
        raise parser.lexer.error(f"formula is nested more than {MAX_DEPTH} levels deep", 0)
    return f, tuple(parser.sites)


def parse(text: str, *, file: str = "", field: str = "") -> Formula:
    """Parse a formula in Spot's syntax.

    Args:
        text: the formula, e.g. ``"G !visible(x, R) & F visible(x, G)"``.
        file, field: where the text came from, copied into a :class:`SpecSyntaxError`.

    Returns:
        The AST; ``parse(str(f)) == f``.

    Raises:
        SpecSyntaxError: with the 0-based ``column`` of the offending character.

    >>> str(parse("G !visible(x, R) && <> visible(x, G)"))
    'G !visible(x,R) & F visible(x,G)'
    """
    return parse_with_sites(text, file=file, field=field)[0]
