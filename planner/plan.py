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

import dataclasses
import enum
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from planner.core.errors import PlanFileError
from planner.core.geometry import Box

FORMAT = "parkrangers-plan/1"


class PlanStatus(enum.StrEnum):
    """Outcome of a plan search, written as its value (``"found"``, ...) in the plan file.

    >>> PlanStatus("infeasible") is PlanStatus.INFEASIBLE, PlanStatus.FOUND == "found"
    (True, True)
    """

    FOUND = "found"
    INFEASIBLE = "infeasible"
    BUDGET_EXHAUSTED = "budget_exhausted"


PLAN_STATUSES = tuple(s.value for s in PlanStatus)
Bad = Callable[[str, str], Exception]


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanStats:
    """The plan file's ``stats``: the keys of the paper's Table 1, then the refinement loop's.

    Attributes:
        method, encoding: the visibility tests and the SMT encoding used.
        nodes_processed: lattice cells built (Table 1).
        nodes_in_smt: distinct cells with an SMT position variable in the last solve.
        refinements: cells split by refinement.
        label_tests: visibility tests run.
        abstraction_s, planning_s, total_s: time building the abstraction (lattice and
            labels), in the SMT solver, and in all (s, rounded to 0.1 ms).
        rounds, labels, labels_computed, labels_inherited, labels_computed_per_round: the
            refinement loop's counts (written by ``planner.solve``; None = not in the file).

    >>> st = PlanStats(method="fast", encoding="linear", nodes_processed=9, nodes_in_smt=4,
    ...                refinements=1, label_tests=12, abstraction_s=0.5, planning_s=0.25,
    ...                total_s=0.8)
    >>> PlanStats.from_json(st.to_json()) == st, list(st.to_json())[-1]
    (True, 'total_s')
    """

    method: str
    encoding: str
    nodes_processed: int
    nodes_in_smt: int
    refinements: int
    label_tests: int
    abstraction_s: float
    planning_s: float
    total_s: float
    rounds: int | None = None
    labels: int | None = None
    labels_computed: int | None = None
    labels_inherited: int | None = None
    labels_computed_per_round: float | None = None

    def to_json(self) -> dict[str, Any]:
        """The JSON object: every field in order, the optional ones only when set."""
        out = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {k: v for k, v in out.items() if v is not None}

    @classmethod
    def from_json(cls, obj: Mapping[str, Any], bad: Bad | None = None) -> PlanStats:
        """Parse ``stats`` (other keys are ignored); ``bad(field, what)`` builds the error."""
        mk = bad or (lambda where, what: ValueError(f"{where}: {what}"))
        kw: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name not in obj:
                if f.name in STAT_KEYS:
                    raise mk(f"stats.{f.name}", "missing")
                continue
            v = obj[f.name]
            typ = _KINDS[str(f.type).split(" | ")[0]]  # "int | None" -> int
            ok = isinstance(v, str) if typ is str else _is_number(v, integer=typ is int)
            if not ok:
                raise mk(f"stats.{f.name}", f"expected {typ.__name__}, got {v!r}"[:200])
            kw[f.name] = v
        return cls(**kw)


_KINDS: dict[str, type] = {"str": str, "int": int, "float": float}
STAT_KEYS = tuple(f.name for f in dataclasses.fields(PlanStats) if f.default is dataclasses.MISSING)


@dataclass(frozen=True, slots=True, kw_only=True)
class PlanResult:
    """Outcome of :func:`planner.solve.solve_scene` (also the parsed plan file).

    Attributes:
        status: ``found``, ``infeasible`` or ``budget_exhausted`` (a string is converted).
        scene: scene name.
        formula: canonical formula text.
        robots: robot names (the move order within a step).
        horizon: plan length K when found, else the scene's horizon.
        cells: K+1 entries, robot -> cell box (empty unless found).
        waypoints: robot -> 2K+1 points (module docstring).
        certificate: label entries the plan relies on (module docstring).
        stats: the plan-file stats (None when a parsed file has ``"stats": {}``).
        reason: why no plan was found (not written to the file).
        bounds: for plans not found, ``{"max_depth": D, "horizon": H or None}`` (module
            docstring).
    """

    status: PlanStatus
    scene: str
    formula: str
    robots: tuple[str, ...]
    horizon: int
    cells: tuple[Mapping[str, Box], ...] = ()
    waypoints: Mapping[str, tuple[tuple[float, ...], ...]] = field(default_factory=dict)
    certificate: tuple[Mapping[str, Any], ...] = ()
    stats: PlanStats | None = None
    reason: str = ""
    bounds: Mapping[str, int | None] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in PLAN_STATUSES:
            raise ValueError(f"status must be one of {PLAN_STATUSES}, got {self.status!r}")
        object.__setattr__(self, "status", PlanStatus(self.status))
        if self.status is PlanStatus.FOUND and len(self.cells) != self.horizon + 1:
            raise ValueError(f"a found plan needs horizon+1 cells, got {len(self.cells)}")

    @property
    def found(self) -> bool:
        return self.status is PlanStatus.FOUND

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "scene": self.scene,
            "status": self.status.value,
            "formula": self.formula,
            "horizon": self.horizon,
            "robots": list(self.robots),
            "cells": [{r: step[r].to_json() for r in self.robots} for step in self.cells],
            "waypoints": {
                r: [[_num(v) for v in p] for p in pts] for r, pts in self.waypoints.items()
            },
            "certificate": [dict(e) for e in self.certificate],
            "stats": self.stats.to_json() if self.stats is not None else {},
            **({"bounds": dict(self.bounds)} if self.bounds and not self.found else {}),
        }

    @classmethod
    def from_json(cls, obj: Any, *, file: str = "") -> PlanResult:
        """Parse a plan file's JSON object; raises PlanFileError naming the field."""

        def bad(where: str, what: str) -> PlanFileError:
            return PlanFileError(what, file=file, field=where)

        _check_fields(obj, bad)
        robots = tuple(obj["robots"])
        cells = _cells_from_json(obj["cells"], robots, bad)
        if obj["status"] == PlanStatus.FOUND and len(cells) != obj["horizon"] + 1:
            raise bad(
                "cells", f"expected horizon+1 = {obj['horizon'] + 1} entries, got {len(cells)}"
            )
        return cls(
            status=PlanStatus(obj["status"]),
            scene=obj["scene"],
            formula=obj["formula"],
            robots=robots,
            horizon=obj["horizon"],
            cells=cells,
            waypoints=_waypoints_from_json(obj["waypoints"], bad),
            certificate=tuple(obj["certificate"]),
            stats=PlanStats.from_json(obj["stats"], bad) if obj["stats"] else None,
            bounds=obj["bounds"] if isinstance(obj.get("bounds"), dict) else {},
        )


_FIELDS: tuple[tuple[str, type], ...] = (
    ("scene", str),
    ("status", str),
    ("formula", str),
    ("horizon", int),
    ("robots", list),
    ("cells", list),
    ("waypoints", dict),
    ("certificate", list),
    ("stats", dict),
)


def _check_fields(obj: Any, bad: Bad) -> None:
    """The plan file's top level: format, every field of the right type, a known status."""
    if not isinstance(obj, dict):
        raise bad("", f"expected a JSON object, got {type(obj).__name__}")
    if obj.get("format") != FORMAT:
        raise bad("format", f"expected {FORMAT!r}, got {obj.get('format')!r}")
    for key, typ in _FIELDS:
        if key not in obj:
            raise bad(key, "missing")
        if not isinstance(obj[key], typ) or (typ is int and isinstance(obj[key], bool)):
            raise bad(key, f"expected {typ.__name__}, got {obj[key]!r}"[:200])
    if obj["status"] not in PLAN_STATUSES:
        raise bad("status", f"expected one of {PLAN_STATUSES}, got {obj['status']!r}")
    if not all(isinstance(r, str) for r in obj["robots"]):
        raise bad("robots", f"expected names, got {obj['robots']!r}")
    for i, e in enumerate(obj["certificate"]):
        if not isinstance(e, dict):
            raise bad(f"certificate[{i}]", "expected an object")


def _cells_from_json(steps: list, robots: tuple[str, ...], bad: Bad) -> tuple[dict[str, Box], ...]:
    cells = []
    for k, step in enumerate(steps):
        if not isinstance(step, dict) or set(step) != set(robots):
            raise bad(f"cells[{k}]", f"expected one box per robot {list(robots)}")
        cells.append({r: box_from_json(step[r], bad, f"cells[{k}].{r}") for r in robots})
    return tuple(cells)


def _waypoints_from_json(obj: dict, bad: Bad) -> dict[str, tuple[tuple[float, ...], ...]]:
    waypoints = {}
    for r, pts in obj.items():
        if not isinstance(pts, list) or not all(_is_point(p) for p in pts):
            raise bad(f"waypoints.{r}", "expected a list of points")
        waypoints[r] = tuple(tuple(float(v) for v in p) for p in pts)
    return waypoints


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


def _is_number(v: Any, *, integer: bool = False) -> bool:
    """An int (or, unless ``integer``, a float) that is not a bool."""
    return isinstance(v, int if integer else int | float) and not isinstance(v, bool)


def _is_point(p: Any) -> bool:
    return isinstance(p, list) and len(p) in (2, 3) and all(_is_number(v) for v in p)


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
