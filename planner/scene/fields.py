"""Typed readers for the values of a parsed TOML document, with field paths in every error.

The scene loader (:mod:`planner.scene.load`) reads every value through :class:`FieldReader`,
so each message names the file, the field path and the value as the user wrote it:
``scenes/x.toml: obstacles[3].max: must exceed min [1, 1, 0] in every coordinate, got [1, 1, 0]``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from typing import Any

import numpy as np

from planner.core.errors import SceneError
from planner.core.geometry import Box

NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")


def toml_repr(v: Any) -> str:
    """A value as the user wrote it (TOML spelling), shortened."""
    if isinstance(v, bool):
        s = "true" if v else "false"
    elif isinstance(v, float):
        s = str(int(v)) if v.is_integer() else repr(v)
    elif isinstance(v, int):
        s = str(v)
    elif isinstance(v, str):
        s = '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(v, (list, tuple)):
        s = "[" + ", ".join(toml_repr(x) for x in v) + "]"
    elif isinstance(v, Mapping):
        s = "{" + ", ".join(f"{k} = {toml_repr(x)}" for k, x in v.items()) + "}"
    elif isinstance(v, np.ndarray):
        s = toml_repr(v.tolist())
    else:
        s = type(v).__name__
    s = s.replace("\n", " ")
    return s if len(s) <= 80 else s[:77] + "..."


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, Mapping):
        return "a table"
    return "a " + type(v).__name__


class FieldReader:
    """Typed reads of one document's values; every error names the file and the field path.

    Args:
        file: the document's file name, for error messages ("" when built in code).

    Attributes:
        dims: the scene's dimensions (2 or 3): the length :meth:`vector` expects by default.
    """

    def __init__(self, file: str) -> None:
        self.file = file
        self.dims = 3

    def err(self, what: str, where: str) -> SceneError:
        return SceneError(what, file=self.file, field=where)

    def table(self, v: Any, where: str, *, required: tuple[str, ...], optional: tuple[str, ...]):
        if not isinstance(v, Mapping):
            raise self.err(f"must be a table, got {_type_name(v)} {toml_repr(v)}", where)
        allowed = required + optional
        for key in v:
            if key not in allowed:
                sub = f"{where}.{key}" if where else str(key)
                raise self.err(f"unknown key (allowed: {', '.join(allowed)})", sub)
        for key in required:
            if key not in v:
                sub = f"{where}.{key}" if where else key
                raise self.err("missing (required)", sub)
        return v

    def array(self, v: Any, where: str) -> list:
        if not isinstance(v, list):
            raise self.err(f"must be an array, got {_type_name(v)} {toml_repr(v)}", where)
        return v

    def string(self, v: Any, where: str) -> str:
        if not isinstance(v, str):
            raise self.err(f"must be a string, got {_type_name(v)} {toml_repr(v)}", where)
        return v

    def integer(self, v: Any, where: str, *, lo: int | None = None, hi: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(f"must be an integer, got {_type_name(v)} {toml_repr(v)}", where)
        if lo is not None and v < lo or hi is not None and v > hi:
            rng = (
                f"from {lo} to {hi}"
                if lo is not None and hi is not None
                else (f">= {lo}" if lo is not None else f"<= {hi}")
            )
            raise self.err(f"must be {rng}, got {v}", where)
        return v

    def boolean(self, v: Any, where: str) -> bool:
        """``v`` if it is a boolean."""
        if not isinstance(v, bool):
            raise self.err(f"must be true or false, got {_type_name(v)} {toml_repr(v)}", where)
        return v

    def number(self, v: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(f"must be a number, got {_type_name(v)} {toml_repr(v)}", where)
        x = float(v)
        if not math.isfinite(x):
            raise self.err(f"must be finite, got {toml_repr(v)}", where)
        if positive and x <= 0:
            raise self.err(f"must be > 0, got {toml_repr(v)}", where)
        if nonneg and x < 0:
            raise self.err(f"must be >= 0, got {toml_repr(v)}", where)
        return x

    def vector(self, v: Any, where: str, n: int) -> tuple[float, ...]:
        arr = self.array(v, where)
        if len(arr) != n:
            what = f"{self.dims}D scene" if n == self.dims else f"{n} coordinates expected"
            raise self.err(f"must have {n} coordinates ({what}), got {toml_repr(v)}", where)
        return tuple(self.number(x, f"{where}[{i}]") for i, x in enumerate(arr))

    def box(self, d: Mapping, where: str, n: int, *, keys: tuple[str, str] = (".min", ".max")):
        """Box from ``d["min"]``, ``d["max"]``; fields named ``where + keys[0|1]``."""
        lo = self.vector(d["min"], f"{where}{keys[0]}", n)
        hi = self.vector(d["max"], f"{where}{keys[1]}", n)
        if any(a >= b for a, b in zip(lo, hi)):
            what = f"must exceed min {toml_repr(lo)} in every coordinate, got {toml_repr(hi)}"
            raise self.err(what, f"{where}{keys[1]}")
        return Box(lo, hi)

    def name(self, v: Any, where: str) -> str:
        s = self.string(v, where)
        if not NAME_RE.fullmatch(s):
            raise self.err(f"must match [A-Za-z_][A-Za-z0-9_-]*, got {toml_repr(s)}", where)
        return s

    def choice(self, v: Any, where: str, options: tuple[str, ...]) -> str:
        s = self.string(v, where)
        if s not in options:
            raise self.err(f"must be one of {', '.join(options)}, got {toml_repr(s)}", where)
        return s

    def tables(self, data: Mapping, key: str) -> list:
        v = data.get(key, [])
        arr = self.array(v, key)
        for i, t in enumerate(arr):
            if not isinstance(t, Mapping):
                raise self.err(
                    f"must be a table ([[{key}]]), got {_type_name(t)} {toml_repr(t)}", f"{key}[{i}]"
                )
        return arr
