"""Plan results and the plan file (``"format": "parkrangers-plan/1"``).

A found plan of K steps (K <= the scene's horizon; the first plan found is a shortest one)
has ``"horizon": K`` and K+1 entries in ``cells`` (entry 0 holds every robot's start cell).
Plans that are not found carry the horizon bound tried and empty ``cells``, ``waypoints`` and
``certificate``, plus ``"bounds": {"max_depth": D, "horizon": H}``: what an ``infeasible``
verdict proves (no plan with cells of depth <= D and at most H steps; ``"horizon": null``
means any number of steps), or how far a ``budget_exhausted`` search got.

Waypoints (per robot, 2K+1 points, scene dimensions): index 2k is where the robot rests at
plan step k (index 0 is its start; later the centre of its step-k cell, or the previous rest
point when it stayed), index 2k+1 is the centre of the face shared by its step-k and step-(k+1) cells (a copy of point 2k when it stays).
So segment 2k -> 2k+1 lies in the step-k cell and segment 2k+1 -> 2k+2 in the step-(k+1) cell;
cells are free for the robot's radius, so every point of them is clear of obstacles by it.

Execution contract: within step k -> k+1 the robots move one at a time in the order of
``robots`` (robot 1 flies 2k -> 2k+1 -> 2k+2 while the others hold, then robot 2, ...). The
planner only returns plans that stay valid under this order (planner.smt.problem docstring).

Certificate entries: ``{"step", "robot", "cell", "target", "target_box", "status", "proof"}``
(+ ``free_segment`` / ``blocked_segment`` for PARTIAL). ``target`` is a region or a robot; for a
robot, ``target_box`` is that robot's cell. Entries with ``"moved": j`` describe the
intermediate state between steps k and k+1 in which the first j robots have moved.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from planner.core.errors import PlanFileError
from planner.core.geometry import Box

FORMAT = "parkrangers-plan/1"
PLAN_STATUSES = ("found", "infeasible", "budget_exhausted")
STAT_KEYS = (
    "method",
    "encoding",
    "nodes_processed",
    "nodes_in_smt",
    "refinements",
    "label_tests",
    "abstraction_s",
    "planning_s",
    "total_s",
)


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanResult:
    """Outcome of :func:`planner.solve.solve_scene` (also the parsed plan file).

    Attributes:
        status: ``found``, ``infeasible`` or ``budget_exhausted``.
        scene: scene name.
        formula: canonical formula text.
        robots: robot names (the move order within a step).
        horizon: plan length K when found, else the scene's horizon.
        cells: K+1 entries, robot -> cell box (empty unless found).
        waypoints: robot -> 2K+1 points (module docstring).
        certificate: label entries the plan relies on (module docstring).
        stats: the plan-file stats (nodes, refinements, label tests, times; + ``rounds``, ``labels``).
        reason: why no plan was found (not written to the file).
        bounds: for plans not found, ``{"max_depth": D, "horizon": H or None}`` (module
            docstring).
    """

    status: str
    scene: str
    formula: str
    robots: tuple[str, ...]
    horizon: int
    cells: tuple[Mapping[str, Box], ...] = ()
    waypoints: Mapping[str, tuple[tuple[float, ...], ...]] = field(default_factory=dict)
    certificate: tuple[Mapping[str, Any], ...] = ()
    stats: Mapping[str, Any] = field(default_factory=dict)
    reason: str = ""
    bounds: Mapping[str, int | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in PLAN_STATUSES:
            raise ValueError(f"status must be one of {PLAN_STATUSES}, got {self.status!r}")
        if self.status == "found" and len(self.cells) != self.horizon + 1:
            raise ValueError(f"a found plan needs horizon+1 cells, got {len(self.cells)}")

    @property
    def found(self) -> bool:
        return self.status == "found"

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "scene": self.scene,
            "status": self.status,
            "formula": self.formula,
            "horizon": self.horizon,
            "robots": list(self.robots),
            "cells": [{r: step[r].to_json() for r in self.robots} for step in self.cells],
            "waypoints": {
                r: [[_num(v) for v in p] for p in pts] for r, pts in self.waypoints.items()
            },
            "certificate": [dict(e) for e in self.certificate],
            "stats": dict(self.stats),
            **({"bounds": dict(self.bounds)} if self.bounds and not self.found else {}),
        }

    @classmethod
    def from_json(cls, obj: Any, *, file: str = "") -> PlanResult:
        """Parse a plan file's JSON object; raises PlanFileError naming the field."""

        def bad(where: str, what: str) -> PlanFileError:
            return PlanFileError(what, file=file, field=where)

        if not isinstance(obj, dict):
            raise bad("", f"expected a JSON object, got {type(obj).__name__}")
        if obj.get("format") != FORMAT:
            raise bad("format", f"expected {FORMAT!r}, got {obj.get('format')!r}")
        for key, typ in (
            ("scene", str),
            ("status", str),
            ("formula", str),
            ("horizon", int),
            ("robots", list),
            ("cells", list),
            ("waypoints", dict),
            ("certificate", list),
            ("stats", dict),
        ):
            if key not in obj:
                raise bad(key, "missing")
            if not isinstance(obj[key], typ) or (typ is int and isinstance(obj[key], bool)):
                raise bad(key, f"expected {typ.__name__}, got {obj[key]!r}"[:200])
        if obj["status"] not in PLAN_STATUSES:
            raise bad("status", f"expected one of {PLAN_STATUSES}, got {obj['status']!r}")
        robots = tuple(obj["robots"])
        if not all(isinstance(r, str) for r in robots):
            raise bad("robots", f"expected names, got {obj['robots']!r}")
        cells = []
        for k, step in enumerate(obj["cells"]):
            if not isinstance(step, dict) or set(step) != set(robots):
                raise bad(f"cells[{k}]", f"expected one box per robot {list(robots)}")
            cells.append({r: box_from_json(step[r], bad, f"cells[{k}].{r}") for r in robots})
        waypoints = {}
        for r, pts in obj["waypoints"].items():
            if not isinstance(pts, list) or not all(_is_point(p) for p in pts):
                raise bad(f"waypoints.{r}", "expected a list of points")
            waypoints[r] = tuple(tuple(float(v) for v in p) for p in pts)
        for i, e in enumerate(obj["certificate"]):
            if not isinstance(e, dict):
                raise bad(f"certificate[{i}]", "expected an object")
        if obj["status"] == "found" and len(cells) != obj["horizon"] + 1:
            raise bad(
                "cells", f"expected horizon+1 = {obj['horizon'] + 1} entries, got {len(cells)}"
            )
        return cls(
            status=obj["status"],
            scene=obj["scene"],
            formula=obj["formula"],
            robots=robots,
            horizon=obj["horizon"],
            cells=tuple(cells),
            waypoints=waypoints,
            certificate=tuple(obj["certificate"]),
            stats=obj["stats"],
            bounds=obj["bounds"] if isinstance(obj.get("bounds"), dict) else {},
        )


def box_from_json(obj: Any, bad=None, where: str = "") -> Box:
    """``{"min": [...], "max": [...]}`` -> Box."""
    try:
        return Box.of(obj["min"], obj["max"])
    except (KeyError, TypeError, ValueError) as exc:
        if bad is None:
            raise ValueError(
                f"{where}: expected {{'min': [..], 'max': [..]}}, got {obj!r}"
            ) from exc
        raise bad(where, f"expected {{'min': [..], 'max': [..]}}, got {obj!r}"[:200]) from None


def _is_point(p: Any) -> bool:
    return (
        isinstance(p, list)
        and len(p) in (2, 3)
        and all(isinstance(v, int | float) and not isinstance(v, bool) for v in p)
    )


def _num(v: float) -> float | int:
    return int(v) if float(v).is_integer() else float(v)


def make_waypoints(cells: Sequence[Box], start: Sequence[float]) -> list[tuple[float, ...]]:
    """The 2K+1 waypoints of one robot through its K+1 cells (module docstring)."""
    pts = [tuple(float(v) for v in start)]
    for a, b in zip(cells, cells[1:]):
        if a == b:
            pts += [pts[-1], pts[-1]]
            continue
        face = a.shared_face(b)
        if face is None:
            raise ValueError(f"cells {a} and {b} share no face")
        pts.append(tuple(float(v) for v in face.center))
        pts.append(tuple(float(v) for v in b.center))
    return pts


def certificate_entry(
    *,
    step: int,
    robot: str,
    cell: Box,
    target: str,
    target_box: Box,
    label_json: Mapping[str, Any],
    moved: int = 0,
) -> dict:
    """One certificate entry (``label_json`` = ``Label.to_json()``)."""
    out: dict[str, Any] = {"step": step}
    if moved:
        out["moved"] = moved
    out.update(
        {
            "robot": robot,
            "cell": cell.to_json(),
            "target": target,
            "target_box": target_box.to_json(),
        }
    )
    out.update(label_json)
    return out
