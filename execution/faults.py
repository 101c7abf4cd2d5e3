"""Faults injected into a run: displacement pushes (``parkrangers run --push``) and obstacles
added at run time (``--add-obstacle``).

At control tick ``STEP`` the named drones (all by default) are displaced by ``(DX, DY[, DZ])``
m just before the physics step that produces tick ``STEP``, so the monitor sees the displaced
drone at that tick. ``--add-obstacle TICK:X0,Y0,Z0:X1,Y1,Z1`` inserts the solid box with those
corners before the control step that produces tick ``TICK``. (Wind gusts are the environment's
own, seeded ``wind`` option.)
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

from planner.core.errors import InputError
from planner.core.geometry import Box

_PUSH = re.compile(r"^\s*(\d+)\s*:\s*([^@]+?)\s*(?:@\s*([A-Za-z0-9_,\- ]+))?\s*$")


@dataclass(frozen=True, slots=True, kw_only=True)
class Push:
    """Displace ``robots`` (None = every robot) by ``delta`` (scene dims, m) at control ``tick``."""

    tick: int
    delta: tuple[float, ...]
    robots: tuple[str, ...] | None = None

    def to_json(self) -> dict:
        return {"tick": self.tick, "delta": list(self.delta), "robots": list(self.robots or [])}


def parse_push(text: str, *, dims: int, robots: Sequence[str]) -> Push:
    """Parse ``STEP:DX,DY,DZ[@robot[,robot...]]`` (``DX,DY`` in a 2D scene).

    Raises:
        InputError: naming ``--push`` and the value.
    """

    def bad(what: str) -> InputError:
        return InputError(f"{what}, got {text!r}", field="--push")

    m = _PUSH.match(text)
    if not m:
        raise bad(f"must be STEP:{'DX,DY' if dims == 2 else 'DX,DY,DZ'}[@robot]")
    try:
        delta = tuple(float(v) for v in m.group(2).split(","))
    except ValueError:
        raise bad("the displacement must be numbers") from None
    if len(delta) != dims:
        raise bad(f"the displacement must have {dims} components in this {dims}D scene")
    if not all(math.isfinite(v) for v in delta):
        raise bad("the displacement must be finite")
    tick = int(m.group(1))
    if tick < 1:
        raise bad("STEP must be a control tick >= 1")
    names = None
    if m.group(3):
        names = tuple(n.strip() for n in m.group(3).split(",") if n.strip())
        unknown = [n for n in names if n not in robots]
        if unknown or not names:
            raise bad(f"unknown robot {unknown[0] if unknown else ''!r} (robots: {list(robots)})")
    return Push(tick=tick, delta=delta, robots=names)


def parse_obstacle(text: str, *, dims: int, bounds: Box) -> tuple[int, Box]:
    """Parse ``TICK:X0,Y0,Z0:X1,Y1,Z1`` (``X0,Y0:X1,Y1`` in a 2D scene): (tick, box).

    Raises:
        InputError: naming ``--add-obstacle`` and the value.
    """

    def bad(what: str) -> InputError:
        return InputError(f"{what}, got {text!r}", field="--add-obstacle")

    shape = "TICK:X0,Y0:X1,Y1" if dims == 2 else "TICK:X0,Y0,Z0:X1,Y1,Z1"
    parts = [s.strip() for s in text.split(":")]
    if len(parts) != 3 or not parts[0].isdigit():
        raise bad(f"must be {shape}")
    tick = int(parts[0])
    if tick < 1:
        raise bad("TICK must be a control tick >= 1")
    try:
        lo, hi = (tuple(float(v) for v in s.split(",")) for s in parts[1:])
    except ValueError:
        raise bad("the corners must be numbers") from None
    if len(lo) != dims or len(hi) != dims:
        raise bad(f"each corner must have {dims} coordinates in this {dims}D scene")
    if not all(math.isfinite(v) for v in (*lo, *hi)):
        raise bad("the corners must be finite")
    if not all(b > a for a, b in zip(lo, hi)):
        raise bad("the second corner must be above the first on every axis")
    box = Box(lo, hi)
    if not box.intersects(bounds):
        raise bad(f"the box lies outside the scene bounds {bounds.to_json()}")
    return tick, box
