"""A found plan as a :class:`planner.plan.PlanResult`: cells, waypoints and its certificate.

The certificate lists every label the plan relies on, at every step state and at every
intermediate state (robots moving one at a time) where a robot-robot atom mixes old and new
cells. The result is re-checked by ``planner.validate`` before it is returned.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any

from planner.core.geometry import Box
from planner.plan import PlanResult, PlanStats, PlanStatus, certificate_entry, make_waypoints
from planner.refine.abstraction import Abstraction
from planner.scene import Scene
from planner.smt.problem import state_positions
from planner.validate import validate_plan
from planner.visibility import Label, Status, verify_label

NOT_REVERIFIED = "does not re-verify"  # planner.validate's reason for a rejected label


class UnverifiedLabels(Exception):
    """A found plan relies on labels that ``planner.validate``'s independent re-proof rejects.

    Attributes:
        labels: (cell id, target, status) of each such label. A FULL or OCCLUDED label the
            prover found but the re-proof cannot confirm within its budget (e.g. OCCLUDED by
            the parity shield behind a thin curved wall) is one; the planner demotes them to
            UNKNOWN and plans on instead of returning a plan ``check`` would reject.
    """

    def __init__(self, labels: list[tuple[int, Box | int, Status]], reasons: list[str]) -> None:
        super().__init__("; ".join(reasons))
        self.labels = labels


def certificate(ab: Abstraction, steps: Sequence[Mapping[str, int]]) -> list[dict[str, Any]]:
    """Certificate entries of a plan given as robot -> cell id per step."""
    lat = ab.lattice
    return [
        certificate_entry(
            step=k,
            moved=j,
            robot=atom.a,
            cell=lat.box(cid),
            target=atom.b,
            target_box=target if isinstance(target, Box) else lat.box(target),
            label_json=lab.to_json(),
        )
        for k, j, atom, cid, target, lab in _used_labels(ab, steps)
    ]


def unverified(ab: Abstraction, steps: Sequence[Mapping[str, int]], world: Any) -> list:
    """(cell id, target, status) of the labels the plan relies on that ``verify_label``
    rejects (each distinct label re-proved once).
    """
    lat, out, seen = ab.lattice, [], set()
    for _, _, _, cid, target, lab in _used_labels(ab, steps):
        if (cid, target) in seen:
            continue
        seen.add((cid, target))
        tbox = target if isinstance(target, Box) else lat.box(target)
        if not verify_label(world, lat.box(cid), tbox, label=lab):
            out.append((cid, target, lab.status))
    return out


def _used_labels(
    ab: Abstraction, steps: Sequence[Mapping[str, int]]
) -> Iterator[tuple[int, int, Any, int, Box | int, Label]]:
    """(step, moved, atom, cell id, target, label) of every label the plan relies on."""
    robots = ab.robots
    K = len(steps) - 1
    states = [(k, 0) for k in range(K + 1)]
    states += [(k, j) for k in range(K) for j in range(1, len(robots))]
    for k, j in sorted(states):
        pos = state_positions(steps, robots, (k, j))
        for atom in ab.atoms:
            if atom.pred != "visible" or (j and not ab.is_pair(atom)):
                continue
            target = ab.target(atom, pos)
            if ab.is_pair(atom):
                if (pos[atom.a], pos[atom.b]) not in ab.pairs[atom]:
                    continue
                if j and all(steps[k][r] == pos[r] for r in (atom.a, atom.b)):
                    continue  # not a mixed state for this pair
                if j and all(steps[k + 1][r] == pos[r] for r in (atom.a, atom.b)):
                    continue
            lab = ab.store.get(pos[atom.a], target)
            if lab is None or lab.status is Status.UNKNOWN:
                continue
            yield k, j, atom, pos[atom.a], target, lab


def found_result(
    ab: Abstraction,
    scene: Scene,
    steps: Sequence[Mapping[str, int]],
    *,
    formula: str,
    stats: PlanStats,
    world: Any,
) -> PlanResult:
    """The validated :class:`PlanResult` of a plan (robot -> cell id per step).

    Raises:
        UnverifiedLabels: the plan fails ``planner.validate`` only because some labels it
            relies on do not re-verify (the caller demotes them and plans on).
        AssertionError: the plan fails ``planner.validate`` otherwise (a planner bug, never
            returned).
    """
    cells = tuple({r: ab.lattice.box(step[r]) for r in ab.robots} for step in steps)
    plan = PlanResult(
        status=PlanStatus.FOUND,
        scene=scene.name,
        formula=formula,
        robots=ab.robots,
        horizon=len(steps) - 1,
        cells=cells,
        waypoints={
            r: tuple(make_waypoints([c[r] for c in cells], ab.start[r])) for r in ab.robots
        },
        certificate=tuple(certificate(ab, steps)),
        stats=stats,
    )
    reasons = validate_plan(scene, plan.to_json(), world=world)
    if reasons:
        bad = unverified(ab, steps, world) if all(NOT_REVERIFIED in r for r in reasons) else []
        if bad:
            raise UnverifiedLabels(bad, reasons)
        raise AssertionError("planner produced a plan that fails validation: " + "; ".join(reasons))
    return plan
