"""Finite-trace (LTLf) semantics with three-valued atoms, by dynamic programming over the trace.

A trace is a non-empty sequence of observations ``{atom text: True | False | None}`` keyed by
atom text (``visible(x, R)``; whitespace does not matter, see :mod:`planner.ltl.keys`); every
atom of the formula needs a key and every key must name one. The formula is first put in
negation normal form; a positive literal holds where the atom is True, a negative literal where
it is False (None satisfies neither). Every subformula then gets one boolean numpy array over
the positions, computed from its children's arrays with suffix scans, so the cost is
O(len(trace) * |subformulas|) with numpy doing the inner loop.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import chain
from operator import itemgetter

import numpy as np

from planner.ltl.ast import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Formula,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
    atoms,
    subformulas,
)
from planner.ltl.keys import normalise_observation
from planner.ltl.nnf import nnf

__all__ = ["atom_columns", "evaluate", "evaluate_all"]

Observation = Mapping[str, bool | None]


def atom_columns(
    keys: Sequence[str], trace: Sequence[Observation]
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per atom text: ((n,) bool "is True", (n,) bool "is False").

    ``trace`` must be keyed by exactly ``keys`` (canonical text; see :func:`evaluate_all`).

    Values are read with ``==``, so numpy booleans and 1/0 work too; None (or anything equal
    to neither True nor False) is "neither".
    """
    if not keys:
        return {}
    get = itemgetter(*keys) if len(keys) > 1 else (lambda obs: (obs[keys[0]],))
    rows = [get(obs) for obs in trace]
    # Observations repeat a lot (atoms change rarely): classify each distinct row once.
    index: dict[tuple, int] = {}
    codes = [index.setdefault(row, len(index)) for row in rows]
    table = np.fromiter(chain.from_iterable(index), dtype=object, count=len(index) * len(keys))
    table = table.reshape(len(index), len(keys))
    is_true = np.asarray(table == True, dtype=bool)[codes]  # noqa: E712 - elementwise
    is_false = np.asarray(table == False, dtype=bool)[codes]  # noqa: E712
    return {k: (is_true[:, j], is_false[:, j]) for j, k in enumerate(keys)}


def _next_index(mask: np.ndarray, n: int) -> np.ndarray:
    """(n,) int: the first j >= i with mask[j], or n when there is none."""
    idx = np.where(mask, np.arange(n), n)
    return np.minimum.accumulate(idx[::-1])[::-1]


def _suffix_any(v: np.ndarray) -> np.ndarray:
    return np.logical_or.accumulate(v[::-1])[::-1]


def _suffix_all(v: np.ndarray) -> np.ndarray:
    return np.logical_and.accumulate(v[::-1])[::-1]


def _until(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    """A U b at every i: some j >= i has b, and a holds on i..j-1 (first b before first !a)."""
    nb = _next_index(b, n)
    return (nb < n) & (nb <= _next_index(~a, n))


def evaluate_all(f: Formula, trace: Sequence[Observation]) -> np.ndarray:
    """(len(trace),) bool: the value of ``f`` on every suffix ``trace[i:]``."""
    if isinstance(trace, Mapping) or not isinstance(trace, Sequence):
        raise TypeError("trace must be a sequence of observations (dicts)")
    n = len(trace)
    if n == 0:
        raise ValueError("LTLf is defined on non-empty traces only; got an empty trace")
    for i, obs in enumerate(trace):
        if not isinstance(obs, Mapping):
            raise TypeError(f"trace[{i}] must be a mapping of atom text to bool/None")
    g = nnf(f)
    nodes = subformulas(g)
    keys = sorted({str(a) for a in nodes if isinstance(a, Atom)})
    keyset = {str(a) for a in atoms(f)}  # those of f itself: NNF may simplify some away
    trace = [normalise_observation(obs, keyset, where=f"trace[{i}]") for i, obs in enumerate(trace)]
    columns = atom_columns(keys, trace)
    val: dict[Formula, np.ndarray] = {}
    for node in nodes:
        if isinstance(node, Const):
            v = np.full(n, node.value, dtype=bool)
        elif isinstance(node, Atom):
            v = columns[str(node)][0]
        elif isinstance(node, Not):  # NNF: the argument is an atom
            v = columns[str(node.arg)][1]
        elif isinstance(node, And):
            v = val[node.left] & val[node.right]
        elif isinstance(node, Or):
            v = val[node.left] | val[node.right]
        elif isinstance(node, Next | WeakNext):
            v = np.empty(n, dtype=bool)
            v[:-1] = val[node.arg][1:]
            v[-1] = isinstance(node, WeakNext)
        elif isinstance(node, Eventually):
            v = _suffix_any(val[node.arg])
        elif isinstance(node, Always):
            v = _suffix_all(val[node.arg])
        elif isinstance(node, Until):
            v = _until(val[node.left], val[node.right], n)
        elif isinstance(node, Release):  # a R b = !(!a U !b)
            v = ~_until(~val[node.left], ~val[node.right], n)
        else:  # pragma: no cover - nnf() returns only the types above
            raise TypeError(f"unexpected node in NNF: {node!r}")
        val[node] = v
    return val[g]


def evaluate(f: Formula, trace: Sequence[Observation]) -> bool:
    """Whether the finite trace satisfies ``f`` (at position 0).

    Args:
        f: any formula (put in NNF internally).
        trace: non-empty sequence of observations ``{atom text: True | False | None}``, one
            key per atom of ``f`` (whitespace in the keys does not matter).

    Raises:
        ValueError: empty trace. AtomKeyError (a ValueError): a key names no atom of ``f``,
            or an atom of ``f`` has no key. TypeError: not a sequence of mappings.

    >>> from planner.ltl.parser import parse
    >>> evaluate(parse("X visible(x,R)"), [{"visible(x,R)": True}])
    False
    >>> evaluate(parse("WX visible(x,R)"), [{"visible(x,R)": True}])
    True
    >>> evaluate(parse("G !visible(x, R)"), [{"visible(x, R)": True}])
    False
    """
    return bool(evaluate_all(f, trace)[0])
