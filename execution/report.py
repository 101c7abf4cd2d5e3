"""The run report (``parkrangers-run/1``): a typed value, its JSON form, schema check, summary.

:class:`RunReport` holds the fields every report has (``docs/running.md``, "Run report");
:class:`RunDetails` the additions this project writes after them:

* ``plan_steps`` / ``steps_reached`` / ``stop_reason`` (``completed``, ``violation``,
  ``collision``, ``timeout``) / ``presumably`` (the LTLf value had the run ended there);
* ``violation_atom`` and ``violation_atoms``: the atom(s) whose value at ``violation_tick``
  made the monitor's verdict VIOLATED (``null`` / ``[]`` when nothing was violated);
* ``cell_excursion_m``: robot -> its largest distance outside its planned cell(s);
  ``excursion_m``: per tick, the largest distance of any robot outside its planned cell(s);
* ``plan_comparison``: for every atom the plan relied upon (certificate labels, ``in`` atoms
  decided by the cells), per tick ``true`` (held as planned), ``false`` (did not) or ``null``
  (not relied upon at that tick), plus ``all_held`` and the ``first_failure``;
* ``seed``, ``control_hz`` and ``faults`` (``wind``, ``push``, ``add_obstacle`` when given);
* ``replans``: one object per replanning of the closed loop (``execution.closed_loop``):
  ``tick``, ``trigger``, ``formula`` (the obligation planned for), ``status``, ``steps``,
  ``labels_reused`` / ``labels_recomputed`` / ``labels_invalidated``, ``planning_s`` ...
  (``[]`` when nothing triggered one; absent with ``--no-replan`` and in older reports).

>>> rep = RunReport(scene="s", formula="F visible(x,G)", verdict="SATISFIED",
...                 violation_tick=None, collisions=[], sim_time_s=0.02, wall_time_s=0.1,
...                 max_cell_excursion_m=0.0, ticks=[0.0, 0.02],
...                 trajectory={"x": [[0, 0, 0], [0, 0, 1]]},
...                 atoms={"visible(x,G)": [None, True]}, plan_step=[0, 0])
>>> doc = rep.to_json()
>>> list(doc)[:4], check_report(doc)
(['format', 'scene', 'formula', 'verdict'], [])
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from planner.ltl import Verdict

FORMAT = "parkrangers-run/1"
VERDICTS = tuple(v.value for v in Verdict)


class StopReason(enum.StrEnum):
    """Why a flight ended (``stop_reason``; a str: compares equal to its value)."""

    COMPLETED = "completed"
    VIOLATION = "violation"
    COLLISION = "collision"
    TIMEOUT = "timeout"
    INFEASIBLE = "infeasible"  # a replan found no plan: the drones stopped in safe hover


STOP_REASONS = tuple(s.value for s in StopReason)


@dataclass(slots=True, kw_only=True)
class RunDetails:
    """The report's additions (module docstring), written after the fixed fields, in order."""

    plan_steps: int
    steps_reached: int
    stop_reason: StopReason
    presumably: bool
    violation_atom: str | None
    violation_atoms: list[str]
    cell_excursion_m: dict[str, float]
    excursion_m: list[float]
    plan_comparison: dict[str, Any]
    seed: int
    control_hz: int
    faults: dict[str, Any]
    replans: list[dict[str, Any]] | None = None  # None (not written): a fixed-plan flight

    def __post_init__(self) -> None:
        self.stop_reason = StopReason(self.stop_reason)


@dataclass(slots=True, kw_only=True)
class RunReport:
    """A flown run: every field of ``parkrangers-run/1``, then the optional :class:`RunDetails`.

    Attributes:
        scene, formula: the scene's name and the formula as written.
        verdict: ``SATISFIED``, ``VIOLATED`` or ``INCONCLUSIVE`` (a string is converted).
        violation_tick: the tick at which the run was violated (None otherwise).
        collisions: ``{"tick", "robot", "with"}`` per collision.
        sim_time_s, wall_time_s: simulated and wall-clock duration in s.
        max_cell_excursion_m: the largest distance of a robot outside its planned cell(s).
        ticks: monitor ticks in sim seconds.
        trajectory: robot -> its position (scene dims) at every tick.
        atoms: atom text -> its value at every tick (True, False, None = neither).
        plan_step: the plan step being flown at every tick.
        details: the additions, or None.
    """

    scene: str
    formula: str
    verdict: Verdict
    violation_tick: int | None
    collisions: list[dict[str, Any]]
    sim_time_s: float
    wall_time_s: float
    max_cell_excursion_m: float
    ticks: list[float]
    trajectory: dict[str, list[list[float]]]
    atoms: dict[str, list[bool | None]]
    plan_step: list[int]
    details: RunDetails | None = None

    def __post_init__(self) -> None:
        self.verdict = Verdict(self.verdict)

    def to_json(self) -> dict[str, Any]:
        """The JSON object: ``format``, the fields in order, then the details' fields."""
        doc: dict[str, Any] = {"format": FORMAT}
        for f in _FIXED:
            doc[f.name] = _plain(getattr(self, f.name))
        if self.details is not None:
            for f in dataclasses.fields(self.details):
                value = getattr(self.details, f.name)
                if value is None and f.default is None:  # an optional addition left out
                    continue
                doc[f.name] = _plain(value)
        return doc

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> RunReport:
        """Parse a report's JSON object (ValueError naming the defects when malformed);
        the details are read when every one of their fields is present.
        """
        errs = check_report(doc)
        if errs:
            raise ValueError("; ".join(errs))
        fields = dataclasses.fields(RunDetails)
        need = [f.name for f in fields if f.default is dataclasses.MISSING]
        names = [f.name for f in fields if f.name in doc]
        details = RunDetails(**{k: doc[k] for k in names}) if all(k in doc for k in need) else None
        return cls(**{f.name: doc[f.name] for f in _FIXED}, details=details)


_FIXED = tuple(f for f in dataclasses.fields(RunReport) if f.name != "details")


def _plain(v: Any) -> Any:
    """An enum member as its value (the JSON holds plain strings)."""
    return v.value if isinstance(v, enum.Enum) else v


def _is_num(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def check_report(rep: object) -> list[str]:
    """Reasons why ``rep`` is not a well-formed ``parkrangers-run/1`` report ([] when it is)."""
    if not isinstance(rep, dict):
        return ["report: must be an object"]
    errs = _check_scalars(rep)
    ticks = rep.get("ticks")
    if not isinstance(ticks, list) or not ticks or not all(_is_num(t) for t in ticks):
        errs.append("ticks: must be a non-empty list of numbers")
        return errs
    n = len(ticks)
    if any(b < a for a, b in zip(ticks, ticks[1:])):
        errs.append("ticks: must not decrease")
    vt = rep.get("violation_tick")
    if vt is not None and isinstance(vt, int) and vt >= n:
        errs.append(f"violation_tick: {vt} is past the last tick {n - 1}")
    errs += _check_trajectory(rep.get("trajectory"), n)
    errs += _check_atoms(rep.get("atoms"), n)
    steps = rep.get("plan_step")
    if not isinstance(steps, list) or len(steps) != n or not all(isinstance(s, int) for s in steps):
        errs.append(f"plan_step: must have one integer per tick ({n})")
    elif any(b < a for a, b in zip(steps, steps[1:])):
        errs.append("plan_step: must not decrease")
    return errs + _check_collisions(rep.get("collisions"))


def _check_scalars(rep: dict) -> list[str]:
    """The format, names, verdict, violation tick and the times."""
    errs: list[str] = []

    def need(name: str, ok: bool, what: str) -> None:
        if not ok:
            errs.append(f"{name}: {what}, got {rep.get(name)!r:.80}")

    need("format", rep.get("format") == FORMAT, f"must be {FORMAT!r}")
    need("scene", isinstance(rep.get("scene"), str), "must be a string")
    need("formula", isinstance(rep.get("formula"), str), "must be a string")
    need("verdict", rep.get("verdict") in VERDICTS, f"must be one of {VERDICTS}")
    vt = rep.get("violation_tick")
    need(
        "violation_tick", vt is None or (isinstance(vt, int) and vt >= 0), "must be null or a tick"
    )
    if rep.get("verdict") == Verdict.VIOLATED and vt is None:
        errs.append("violation_tick: a VIOLATED run names its tick")
    for name in ("sim_time_s", "wall_time_s", "max_cell_excursion_m"):
        need(name, _is_num(rep.get(name)) and rep[name] >= 0, "must be a number >= 0")
    return errs


def _check_trajectory(traj: object, n: int) -> list[str]:
    """``trajectory``: every robot has one position (2 or 3 numbers) per tick."""
    if not isinstance(traj, dict) or not traj:
        return ["trajectory: must map every robot to its positions"]
    errs = []
    for robot, pts in traj.items():
        if not isinstance(pts, list) or len(pts) != n:
            errs.append(f"trajectory.{robot}: must have one position per tick ({n})")
        elif not all(
            isinstance(p, list) and len(p) in (2, 3) and all(map(_is_num, p)) for p in pts
        ):
            errs.append(f"trajectory.{robot}: positions must be lists of 2 or 3 numbers")
    return errs


def _check_atoms(atoms: object, n: int) -> list[str]:
    """``atoms``: every atom has one value (true, false or null) per tick."""
    if not isinstance(atoms, dict):
        return ["atoms: must map atom text to values per tick"]
    errs = []
    for atom, vals in atoms.items():
        if not isinstance(vals, list) or len(vals) != n:
            errs.append(f"atoms.{atom}: must have one value per tick ({n})")
        elif not all(v is None or isinstance(v, bool) for v in vals):
            errs.append(f"atoms.{atom}: values must be true, false or null")
    return errs


def _check_collisions(cols: object) -> list[str]:
    if not isinstance(cols, list):
        return ["collisions: must be a list"]
    return [
        f"collisions[{j}]: must be {{tick, robot, with}}"
        for j, c in enumerate(cols)
        if not (
            isinstance(c, dict)
            and isinstance(c.get("tick"), int)
            and isinstance(c.get("robot"), str)
            and isinstance(c.get("with"), str)
        )
    ]


def summary_lines(rep: Mapping, *, files: Mapping[str, str] | None = None) -> list[str]:
    """A few human-readable lines: verdict, steps, times, excursion, violation, files."""
    lines = [f"verdict: {rep['verdict']}"]
    if "plan_steps" in rep:
        lines.append(
            f"plan steps: {rep.get('steps_reached', '?')}/{rep['plan_steps']} reached ({rep.get('stop_reason', '?')})"
        )
    lines.append(f"sim time: {rep['sim_time_s']:.2f} s   wall time: {rep['wall_time_s']:.2f} s")
    lines.append(f"max cell excursion: {rep['max_cell_excursion_m']:.3f} m")
    if rep.get("violation_tick") is not None:
        t = rep["ticks"][rep["violation_tick"]]
        atoms = ", ".join(rep.get("violation_atoms") or []) or "?"
        lines.append(f"violation: tick {rep['violation_tick']} (t = {t:.3f} s), atom {atoms}")
    for c in rep.get("collisions", []):
        lines.append(f"collision: tick {c['tick']}, robot {c['robot']} with {c['with']}")
    lines += [replan_line(e) for e in rep.get("replans", [])]
    for what, path in (files or {}).items():
        lines.append(f"{what}: {path}")
    return lines


def replan_line(entry: Mapping[str, Any]) -> str:
    """One line about one replanning (stderr of ``parkrangers run``, the summary)."""
    head = f"replan at tick {entry['tick']} ({entry['trigger']}: {entry.get('detail', '')})"
    if entry.get("reason"):
        return f"{head}: {entry['reason']}"
    if entry.get("status") == "satisfied":
        return f"{head}: nothing left to satisfy"
    return (
        f"{head}: {entry.get('steps')} steps for {entry['formula']!r} in "
        f"{entry.get('planning_s', 0.0):.2f} s, labels {entry.get('labels_reused', 0)} reused / "
        f"{entry.get('labels_recomputed', 0)} computed / {entry['labels_invalidated']} invalidated"
    )


def dumps_report(rep: Mapping) -> str:
    """The report as JSON text: one top-level field per line, each value compact."""
    body = ",\n".join(
        f"  {json.dumps(k)}: {json.dumps(v, separators=(', ', ': '))}" for k, v in rep.items()
    )
    return "{\n" + body + "\n}\n"
