"""Atom keys of observations: whitespace-insensitive, and exactly the formula's atoms.

An observation maps atom text to a value (``True``, ``False``, ``None`` = neither). Keys are
compared after removing all whitespace, so ``"visible(x, R)"`` and ``"visible(x,R)"`` name the
same atom. A key that names no atom of the formula, or an atom of the formula without a key,
is an :class:`~planner.core.errors.AtomKeyError` (a ``ValueError``) naming it: a misspelt key
must not silently read as False.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import Any

from planner.core.errors import AtomKeyError

__all__ = ["canonical_key", "normalise_observation"]


def canonical_key(key: str) -> str:
    """``key`` without whitespace: ``canonical_key("visible( x, R )") == "visible(x,R)"``."""
    if not isinstance(key, str):
        raise AtomKeyError(f"atom key must be a string, got {key!r}", key=repr(key))
    return "".join(key.split())


def normalise_observation(
    obs: Mapping[str, Any], keys: Collection[str], *, where: str = "observation"
) -> dict[str, Any]:
    """``obs`` keyed by canonical atom text, checked against the formula's atoms ``keys``.

    Args:
        obs: atom text (any spacing) -> value.
        keys: the canonical texts of every atom of the formula.
        where: names the observation in messages, e.g. ``trace[3]``.

    Raises:
        AtomKeyError: a key names no atom of the formula, two keys name the same atom, or an
            atom of the formula has no key.

    >>> normalise_observation({"visible(x, R)": True}, ["visible(x,R)"])
    {'visible(x,R)': True}
    """
    keyset = keys if isinstance(keys, set | frozenset) else set(keys)
    if obs.keys() == keyset:  # the common case: already canonical and complete
        return dict(obs)
    out: dict[str, Any] = {}
    for key, value in obs.items():
        canon = canonical_key(key)
        if canon not in keyset:
            known = ", ".join(sorted(keyset)) or "none"
            raise AtomKeyError(
                f"{where}: atom {key!r} is not an atom of the formula (its atoms: {known})",
                key=key,
            )
        if canon in out:
            raise AtomKeyError(f"{where}: atom {key!r} is given twice", key=key)
        out[canon] = value
    missing = [k for k in sorted(keyset) if k not in out]
    if missing:
        raise AtomKeyError(f"{where}: atom {missing[0]!r} has no value", key=missing[0])
    return out
