"""What a run's trace says about its plan and spec: relied atoms, plan comparison, blame.

:func:`relied_atoms` and :func:`compare_with_plan` give the report's ``plan_comparison``;
:func:`blame` names the atom(s) behind a violation (``violation_atom(s)``); :func:`region_roles`
colours regions in the recording and the picture (avoid / target / mixed / other).
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence

from planner.core.geometry import Box
from planner.core.model import Scene
from planner.ltl import Monitor, Verdict, parse
from planner.ltl.ast import Atom, Formula, Iff, Implies, Not, atoms

# label status -> the atom value a point of the cell must show
_EXPECTED = {"FULL": True, "OCCLUDED": False}


def _key(box: Box) -> tuple:
    return (tuple(float(v) for v in box.lo), tuple(float(v) for v in box.hi))


def relied_atoms(
    plan: Mapping, scene: Scene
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


def _in_atoms(formula: str, scene: Scene) -> dict[str, list[str]]:
    """Robot -> regions R of the ``in(robot, R)`` atoms in the formula."""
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
    formula: Formula, trace: Sequence[Mapping[str, bool | None]], tick: int, *, final: bool = False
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


def atom_polarity(formula: Formula) -> dict[str, set[bool]]:
    """Atom text -> the polarities it occurs with (True positive, False negative) in NNF.

    Computed on the formula itself: ``!`` flips, the left side of ``->`` flips, ``<->`` gives
    both; temporal operators keep the polarity (NNF pushes negations through them).
    """
    out: dict[str, set[bool]] = {}

    def walk(f: Formula, pos: bool) -> None:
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


def region_roles(formula: Formula, regions: Sequence[str]) -> dict[str, str]:
    """Region name -> ``avoid`` (only in negative visible/in literals), ``target`` (only in
    positive ones), ``mixed`` (both) or ``other`` (not in the formula).
    """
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


