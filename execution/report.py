"""Run report (``parkrangers-run/1``) helpers: plan comparison, blame, schema check, summary.

The fixed fields of the run report (``parkrangers-run/1``) come first; this module adds:

* ``plan_steps`` / ``steps_reached`` / ``stop_reason`` (``completed``, ``violation``,
  ``collision``, ``timeout``) / ``presumably`` (the LTLf value had the run ended there);
* ``violation_atom`` and ``violation_atoms``: the atom(s) whose value at ``violation_tick``
  made the monitor's verdict VIOLATED (``null`` / ``[]`` when nothing was violated);
* ``cell_excursion_m``: robot -> its largest distance outside its planned cell(s);
  ``excursion_m``: per tick, the largest distance of any robot outside its planned cell(s);
* ``plan_comparison``: for every atom the plan relied upon (certificate labels, ``in`` atoms
  decided by the cells), per tick ``true`` (held as planned), ``false`` (did not) or ``null``
  (not relied upon at that tick), plus ``all_held`` and the ``first_failure``;
* ``seed`` and ``faults`` (``wind``, ``push``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping, Sequence

from planner.geometry import Box

FORMAT = "parkrangers-run/1"
VERDICTS = ("SATISFIED", "VIOLATED", "INCONCLUSIVE")
STOP_REASONS = ("completed", "violation", "collision", "timeout")

# label status -> the atom value a point of the cell must show
_EXPECTED = {"FULL": True, "OCCLUDED": False}


def _key(box: Box) -> tuple:
    return (tuple(float(v) for v in box.lo), tuple(float(v) for v in box.hi))


def relied_atoms(
    plan: Mapping, scene
) -> dict[tuple[str, tuple], list[tuple[str, str | None, tuple | None, bool]]]:
    """What the plan relies on, indexed by (robot, cell key).

    Returns:
        (robot, cell key) -> list of (atom text, target robot or None, target cell key or None,
        expected value). Certificate labels FULL/OCCLUDED give ``visible`` atoms (a robot target
        only applies while that robot is in ``target_box``); every planned cell decides the
        ``in(robot, R)`` atoms it lies inside (true) or is disjoint from (false).
    """
    robots = set(plan.get("robots", []))
    out: dict[tuple[str, tuple], list] = {}
    for entry in plan.get("certificate", []) or []:
        status = entry.get("status")
        if status not in _EXPECTED:
            continue
        try:
            cell = _key(Box.of(entry["cell"]["min"], entry["cell"]["max"]))
            target = str(entry["target"])
            robot = str(entry["robot"])
        except (KeyError, TypeError, ValueError):
            continue
        tbox = entry.get("target_box")
        other = target if target in robots else None
        okey = _key(Box.of(tbox["min"], tbox["max"])) if other and tbox else None
        atom = f"visible({robot},{target})"
        item = (atom, other, okey, _EXPECTED[status])
        bucket = out.setdefault((robot, cell), [])
        if item not in bucket:
            bucket.append(item)
    regions = {r.name: r.box for r in scene.regions}
    in_atoms = _in_atoms(plan.get("formula", ""), scene)
    for step in plan.get("cells", []) or []:
        for robot, c in step.items():
            box = Box.of(c["min"], c["max"])
            for name in in_atoms.get(robot, ()):
                rbox = regions[name]
                if rbox.contains_box(box):
                    val = True
                elif not box.overlaps_interior(rbox):
                    val = False
                else:
                    continue
                item = (f"in({robot},{name})", None, None, val)
                bucket = out.setdefault((robot, _key(box)), [])
                if item not in bucket:
                    bucket.append(item)
    return out


def _in_atoms(formula: str, scene) -> dict[str, list[str]]:
    """robot -> regions R of the ``in(robot, R)`` atoms in the formula."""
    from planner.ltl import parse
    from planner.ltl.ast import atoms

    try:
        f = parse(formula or scene.spec.formula)
    except Exception:  # noqa: BLE001 - a plan's formula text was validated before
        return {}
    out: dict[str, list[str]] = {}
    for a in atoms(f):
        if a.pred == "in":
            out.setdefault(a.a, []).append(a.b)
    return out


def compare_with_plan(
    relied: Mapping,
    active: Sequence[Mapping[str, Sequence[Box]]],
    atoms: Mapping[str, Sequence[bool | None]],
) -> dict:
    """Per tick, whether each atom the plan relied upon held.

    Args:
        relied: from :func:`relied_atoms`.
        active: per tick, robot -> the planned cells that contain it (or the nearest one).
        atoms: monitored atom values per tick.

    Returns:
        ``{"relied_atoms", "held": {atom: [bool | None per tick]}, "all_held", "first_failure"}``.
    """
    n = len(active)
    names = sorted({item[0] for items in relied.values() for item in items})
    held: dict[str, list[bool | None]] = {a: [None] * n for a in names}
    first = None
    for i, cells in enumerate(active):
        keys = {r: {_key(c) for c in cs} for r, cs in cells.items()}
        for r, ks in keys.items():
            for k in ks:
                for atom, other, okey, expected in relied.get((r, k), ()):
                    if other is not None and okey not in keys.get(other, ()):
                        continue
                    series = atoms.get(atom)
                    if series is None or i >= len(series):
                        continue
                    ok = series[i] is expected
                    prev = held[atom][i]
                    held[atom][i] = ok if prev is None else (prev and ok)
                    if not ok and first is None:
                        first = {
                            "tick": i,
                            "atom": atom,
                            "expected": expected,
                            "observed": series[i],
                        }
    return {
        "relied_atoms": names,
        "held": held,
        "all_held": first is None,
        "first_failure": first,
    }


def blame(
    formula, trace: Sequence[Mapping[str, bool | None]], tick: int, *, final: bool = False
) -> list[str]:
    """Atoms whose value at ``tick`` made the verdict VIOLATED.

    First the atoms that changed at ``tick``: those whose previous value, restored at ``tick``
    alone, avoids the violation. When no change explains it (e.g. an ``F`` never met by the end
    of the trace), every atom that some other value at ``tick`` would have saved. "Avoids" means
    the monitor stays undecided or satisfied at ``tick`` or, with ``final`` (the violation is the
    finite-trace value of the whole trace, ``tick`` its last tick), the trace's value is true.

    Args:
        formula: a parsed :class:`planner.ltl.ast.Formula`.
        trace: monitored atom values per tick (at least ``tick + 1`` entries).
        tick: the tick at which the verdict became VIOLATED.
        final: see above.
    """
    from planner.ltl import Monitor, Verdict

    base = Monitor(formula)
    for obs in trace[:tick]:
        base.step(obs)
    obs = dict(trace[tick])
    prev = trace[tick - 1] if tick > 0 else {}

    def saves(atom: str, alt: bool | None) -> bool:
        m = copy.deepcopy(base)
        v = m.step({**obs, atom: alt})
        if final:
            v = m.finish()
        return v != Verdict.VIOLATED

    changed = [a for a in sorted(obs) if tick > 0 and prev.get(a) != obs[a]]
    culprits = [a for a in changed if saves(a, prev.get(a))]
    if culprits:
        return culprits
    return [a for a in sorted(obs) if any(saves(a, v) for v in (True, False, None) if v != obs[a])]


def _is_num(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def check_report(rep: object) -> list[str]:
    """Reasons why ``rep`` is not a well-formed ``parkrangers-run/1`` report ([] when it is)."""
    if not isinstance(rep, dict):
        return ["report: must be an object"]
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
    if rep.get("verdict") == "VIOLATED" and vt is None:
        errs.append("violation_tick: a VIOLATED run names its tick")
    for name in ("sim_time_s", "wall_time_s", "max_cell_excursion_m"):
        need(name, _is_num(rep.get(name)) and rep[name] >= 0, "must be a number >= 0")
    ticks = rep.get("ticks")
    if not isinstance(ticks, list) or not ticks or not all(_is_num(t) for t in ticks):
        errs.append("ticks: must be a non-empty list of numbers")
        return errs
    n = len(ticks)
    if any(b < a for a, b in zip(ticks, ticks[1:])):
        errs.append("ticks: must not decrease")
    if vt is not None and isinstance(vt, int) and vt >= n:
        errs.append(f"violation_tick: {vt} is past the last tick {n - 1}")
    traj = rep.get("trajectory")
    if not isinstance(traj, dict) or not traj:
        errs.append("trajectory: must map every robot to its positions")
    else:
        for robot, pts in traj.items():
            if not isinstance(pts, list) or len(pts) != n:
                errs.append(f"trajectory.{robot}: must have one position per tick ({n})")
            elif not all(
                isinstance(p, list) and len(p) in (2, 3) and all(map(_is_num, p)) for p in pts
            ):
                errs.append(f"trajectory.{robot}: positions must be lists of 2 or 3 numbers")
    atoms = rep.get("atoms")
    if not isinstance(atoms, dict):
        errs.append("atoms: must map atom text to values per tick")
    else:
        for atom, vals in atoms.items():
            if not isinstance(vals, list) or len(vals) != n:
                errs.append(f"atoms.{atom}: must have one value per tick ({n})")
            elif not all(v is None or isinstance(v, bool) for v in vals):
                errs.append(f"atoms.{atom}: values must be true, false or null")
    steps = rep.get("plan_step")
    if not isinstance(steps, list) or len(steps) != n or not all(isinstance(s, int) for s in steps):
        errs.append(f"plan_step: must have one integer per tick ({n})")
    elif any(b < a for a, b in zip(steps, steps[1:])):
        errs.append("plan_step: must not decrease")
    cols = rep.get("collisions")
    if not isinstance(cols, list):
        errs.append("collisions: must be a list")
    else:
        for j, c in enumerate(cols):
            if not (
                isinstance(c, dict)
                and isinstance(c.get("tick"), int)
                and isinstance(c.get("robot"), str)
                and isinstance(c.get("with"), str)
            ):
                errs.append(f"collisions[{j}]: must be {{tick, robot, with}}")
    return errs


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
    for what, path in (files or {}).items():
        lines.append(f"{what}: {path}")
    return lines


def atom_polarity(formula) -> dict[str, set[bool]]:
    """Atom text -> the polarities it occurs with (True positive, False negative) in NNF.

    Computed on the formula itself: ``!`` flips, the left side of ``->`` flips, ``<->`` gives
    both; temporal operators keep the polarity (NNF pushes negations through them).
    """
    from planner.ltl.ast import Atom, Iff, Implies, Not

    out: dict[str, set[bool]] = {}

    def walk(f, pos: bool) -> None:
        if isinstance(f, Atom):
            out.setdefault(str(f), set()).add(pos)
        elif isinstance(f, Not):
            walk(f.arg, not pos)
        elif isinstance(f, Implies):
            walk(f.left, not pos)
            walk(f.right, pos)
        elif isinstance(f, Iff):
            for side in (f.left, f.right):
                walk(side, pos)
                walk(side, not pos)
        else:
            for c in f.children():
                walk(c, pos)

    walk(formula, True)
    return out


def region_roles(formula, regions: Sequence[str]) -> dict[str, str]:
    """Region name -> ``avoid`` (only in negative visible/in literals), ``target`` (only in
    positive ones), ``mixed`` (both) or ``other`` (not in the formula)."""
    from planner.ltl.ast import atoms

    pol: dict[str, set[bool]] = {}
    signs = atom_polarity(formula)
    for a in atoms(formula):
        if a.b in regions:
            pol.setdefault(a.b, set()).update(signs.get(str(a), set()))
    names = {
        frozenset({False}): "avoid",
        frozenset({True}): "target",
        frozenset({True, False}): "mixed",
    }
    return {r: names.get(frozenset(pol.get(r, set())), "other") for r in regions}


def dumps_report(rep: Mapping) -> str:
    """The report as JSON text: one top-level field per line, each value compact."""
    import json

    body = ",\n".join(
        f"  {json.dumps(k)}: {json.dumps(v, separators=(', ', ': '))}" for k, v in rep.items()
    )
    return "{\n" + body + "\n}\n"
