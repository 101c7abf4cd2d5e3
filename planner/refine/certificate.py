"""A found plan as a :class:`planner.plan.PlanResult`: cells, waypoints and its certificate.

The certificate lists every label the plan relies on, at every step state and at every
intermediate state (robots moving one at a time) where a robot-robot atom mixes old and new
cells. The result is re-checked by ``planner.validate`` before it is returned.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from planner.core.geometry import Box
from planner.plan import PlanResult, PlanStats, PlanStatus, certificate_entry, make_waypoints
from planner.refine.abstraction import Abstraction
from planner.scene import Scene
from planner.smt.problem import state_positions
from planner.validate import validate_plan
from planner.visibility import Status


def certificate(ab: Abstraction, steps: Sequence[Mapping[str, int]]) -> list[dict[str, Any]]:
    """Certificate entries of a plan given as robot -> cell id per step."""
    lat, robots = ab.lattice, ab.robots
    K = len(steps) - 1
    states = [(k, 0) for k in range(K + 1)]
    states += [(k, j) for k in range(K) for j in range(1, len(robots))]
    out = []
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
            out.append(
                certificate_entry(
                    step=k,
                    moved=j,
                    robot=atom.a,
                    cell=lat.box(pos[atom.a]),
                    target=atom.b,
                    target_box=target if isinstance(target, Box) else lat.box(target),
                    label_json=lab.to_json(),
                )
            )
    return out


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
        AssertionError: the plan fails ``planner.validate`` (a planner bug, never returned).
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
        raise AssertionError("planner produced a plan that fails validation: " + "; ".join(reasons))
    return plan
