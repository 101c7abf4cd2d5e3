"""Independent plan validation: re-check a plan file against the scene alone.

Uses a fresh World and fresh label proofs (``planner.visibility.verify_label``: FULL and
OCCLUDED re-proved from the raw triangles by ``planner.visibility.recheck``, sharing no
assumption with the provers), never the lattice, the label cache or the SMT encoder. Checks: the file's fields; robots, scene and
formula match the scene; every cell inside the bounds and free for the robot's radius; the
start inside the step-0 cell; consecutive cells equal or face-adjacent; the 2K+1 waypoints
(planner.plan docstring) inside their cells; every certificate label re-verified and attached
to the cells of its state; the formula true on the three-valued trace derived from the
certificate (a label that is missing means "undetermined"); and the one-robot-at-a-time
condition between steps (planner.smt.problem docstring), re-derived here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from planner.core.errors import InputError
from planner.core.geometry import Box
from planner.ltl import Atom, Formula, Not, evaluate, nnf, parse
from planner.ltl.ast import atoms as formula_atoms
from planner.plan import PlanResult, box_from_json
from planner.scene import Scene
from planner.visibility import Label, Status, verify_label
from planner.world import Occupancy, World

TOL = 1e-9


def validate_plan(
    scene: Scene, plan_dict: Mapping[str, Any], *, world: World | None = None
) -> list[str]:
    """Reasons why the plan is not valid for the scene (empty list = valid).

    Args:
        scene: the loaded scene (the only source of truth).
        plan_dict: the plan file's JSON object.
        world: a World of this scene to reuse (it is geometry only; default: a fresh one).
    """
    try:
        plan = PlanResult.from_json(dict(plan_dict))
    except InputError as exc:
        return [exc.one_line()]
    if not plan.found:
        return [f"status is {plan.status.value!r}: the file holds no plan"]
    world = world or World(scene)
    v = _Validator(scene, plan, world)
    v.run()
    return v.reasons


class _Validator:
    def __init__(self, scene: Scene, plan: PlanResult, world: World) -> None:
        self.scene, self.plan, self.world = scene, plan, world
        self.reasons: list[str] = []
        self.robots = tuple(r.name for r in scene.robots)
        self.regions = {g.name: g.box for g in scene.regions}
        self.K = plan.horizon
        self.labels: dict[tuple[str, Box, str, Box], Status] = {}

    def bad(self, msg: str) -> None:
        self.reasons.append(msg)

    def run(self) -> None:
        scene, plan = self.scene, self.plan
        if plan.scene != scene.name:
            self.bad(f"scene: plan is for {plan.scene!r}, not {scene.name!r}")
        if plan.robots != self.robots:
            self.bad(f"robots: expected {list(self.robots)}, got {list(plan.robots)}")
            return
        self.formula = parse(scene.spec.formula)
        try:
            if parse(plan.formula) != self.formula:
                self.bad(f"formula: {plan.formula!r} is not the scene's formula")
        except InputError as exc:
            self.bad(f"formula: {exc.one_line()}")
        bound = scene.spec.horizon_bound
        if scene.planner.fixed_horizon and bound != self.K:
            self.bad(f"horizon: {self.K} steps, the scene fixes exactly {bound}")
        elif not 1 <= self.K <= bound:
            self.bad(f"horizon: {self.K} steps, the scene allows 1..{bound}")
        self.check_cells()
        if self.reasons:
            return
        self.check_waypoints()
        self.check_certificate()
        if self.reasons:
            return
        self.check_formula()

    # -- geometry -------------------------------------------------------------------------
    def check_cells(self) -> None:
        free: dict[tuple[Box, float], bool] = {}
        d = self.scene.dimensions
        for k, step in enumerate(self.plan.cells):
            for rb in self.scene.robots:
                box = step[rb.name]
                where = f"cells[{k}].{rb.name}"
                if box.dims != d:
                    self.bad(f"{where}: expected {d} coordinates")
                    continue
                if not self.scene.bounds.contains_box(box):
                    self.bad(f"{where}: {box.to_json()} leaves the bounds")
                key = (box, rb.radius)
                if key not in free:
                    free[key] = self.world.box_occupancy(box, radius=rb.radius) == Occupancy.FREE
                if not free[key]:
                    self.bad(f"{where}: {box.to_json()} is not free for radius {rb.radius}")
                if k == 0 and not box.contains_point(rb.start, tol=TOL):
                    self.bad(f"{where}: does not contain the start {list(rb.start)}")
                if k > 0:
                    prev = self.plan.cells[k - 1][rb.name]
                    if prev.dims == d and prev != box and prev.shared_face(box) is None:
                        self.bad(f"{where}: not equal or face-adjacent to cells[{k - 1}]")
        if all(step[r].dims == d for step in self.plan.cells for r in self.robots):
            self.check_separation()

    def check_separation(self) -> None:
        """Robots never share (overlap) cells after the start, nor while moving one at a time."""
        cells, robots = self.plan.cells, self.robots
        for k in range(len(cells)):
            for i, a in enumerate(robots):
                for b in robots[i + 1 :]:
                    if k and cells[k][a].overlaps_interior(cells[k][b]):
                        self.bad(f"cells[{k}]: robots {a} and {b} share a cell")
                    if k + 1 < len(cells) and cells[k + 1][a].overlaps_interior(cells[k][b]):
                        self.bad(f"cells[{k + 1}].{a}: enters {b}'s cell before {b} leaves it")

    def check_waypoints(self) -> None:
        wps = self.plan.waypoints
        if set(wps) != set(self.robots):
            self.bad(f"waypoints: expected one list per robot {list(self.robots)}")
            return
        for rb in self.scene.robots:
            pts = wps[rb.name]
            cells = [step[rb.name] for step in self.plan.cells]
            if len(pts) != 2 * self.K + 1:
                self.bad(f"waypoints.{rb.name}: expected {2 * self.K + 1} points, got {len(pts)}")
                continue
            if any(abs(a - b) > 1e-6 for a, b in zip(pts[0], rb.start)) or len(pts[0]) != len(
                rb.start
            ):
                self.bad(f"waypoints.{rb.name}[0]: not the start {list(rb.start)}")
            for i, p in enumerate(pts):
                k = i // 2
                homes = [cells[k]] if i % 2 == 0 else [cells[k], cells[k + 1]]
                if len(p) != self.scene.dimensions or not all(
                    c.contains_point(p, tol=TOL) for c in homes
                ):
                    self.bad(
                        f"waypoints.{rb.name}[{i}]: {list(p)} outside "
                        + ("its cell" if i % 2 == 0 else "the shared face of its cells")
                    )

    # -- certificate ----------------------------------------------------------------------
    def state_cells(self, k: int, j: int) -> dict[str, Box]:
        cells = self.plan.cells
        return {r: cells[k + 1][r] if i < j else cells[k][r] for i, r in enumerate(self.robots)}

    def check_certificate(self) -> None:
        verified: dict[tuple[Box, Box, str], bool] = {}
        for i, e in enumerate(self.plan.certificate):
            where = f"certificate[{i}]"
            try:
                k, j = int(e["step"]), int(e.get("moved", 0))
                robot, target = str(e["robot"]), str(e["target"])
                cell = box_from_json(e["cell"], where=f"{where}.cell")
                tbox = box_from_json(e["target_box"], where=f"{where}.target_box")
                label = Label.from_json(
                    {
                        x: e[x]
                        for x in ("status", "proof", "free_segment", "blocked_segment")
                        if x in e
                    }
                )
            except (KeyError, TypeError, ValueError) as exc:
                self.bad(f"{where}: malformed entry ({exc})")
                continue
            if not (0 <= k <= self.K and 0 <= j < len(self.robots) and (j == 0 or k < self.K)):
                self.bad(f"{where}: no state step={k} moved={j}")
                continue
            if robot not in self.robots:
                self.bad(f"{where}: unknown robot {robot!r}")
                continue
            pos = self.state_cells(k, j)
            if cell != pos[robot]:
                self.bad(f"{where}: cell is not {robot}'s cell in that state")
                continue
            want = self.regions.get(target) if target in self.regions else pos.get(target)
            if want is None or tbox != want:
                self.bad(f"{where}: target_box is not the box of {target!r} in that state")
                continue
            key = (
                cell,
                tbox,
                label.status.value
                + label.proof
                + str(label.free_segment)
                + str(label.blocked_segment),
            )
            if key not in verified:
                try:
                    verified[key] = bool(verify_label(self.world, cell, tbox, label=label))
                except ValueError as exc:
                    self.bad(f"{where}: cannot verify ({exc})")
                    continue
            if not verified[key]:
                self.bad(
                    f"{where}: {label.status.value} label of {robot} -> {target} at step {k}"
                    " does not re-verify"
                )
                continue
            lk = (robot, cell, target, tbox)
            if self.labels.get(lk, label.status) != label.status:
                self.bad(f"{where}: contradicts another entry for the same pair")
            self.labels[lk] = label.status

    # -- semantics ------------------------------------------------------------------------
    def atom_value(self, atom: Atom, pos: Mapping[str, Box]) -> bool | None:
        cell = pos[atom.a]
        if atom.pred == "in":
            region = self.regions[atom.b]
            if region.contains_box(cell):
                return True
            return False if not cell.intersects(region) else None
        tbox = self.regions[atom.b] if atom.b in self.regions else pos[atom.b]
        status = self.labels.get((atom.a, cell, atom.b, tbox))
        return True if status is Status.FULL else False if status is Status.OCCLUDED else None

    def check_formula(self) -> None:
        atoms = sorted(formula_atoms(self.formula), key=str)
        trace = [
            {str(a): self.atom_value(a, self.state_cells(k, 0)) for a in atoms}
            for k in range(self.K + 1)
        ]
        if not evaluate(self.formula, trace):
            self.bad("formula: does not hold on the trace the certificate proves")
            return
        lits = _literals(nnf(self.formula))
        n = len(self.robots)
        for k in range(self.K):

            def true(state: tuple[int, int]) -> set:
                pos = self.state_cells(*state) if state[1] else self.state_cells(state[0], 0)
                out = set()
                for atom, positive in lits:
                    v = self.atom_value(atom, pos)
                    if (v is True and positive) or (v is False and not positive):
                        out.add((atom, positive))
                return out

            now, nxt = true((k, 0)), true((k + 1, 0))
            mids = [true((k, j)) for j in range(1, n)]
            if not any(
                all(now <= m for m in mids[:p]) and all(nxt <= m for m in mids[p:])
                for p in range(n)
            ):
                self.bad(
                    f"step {k} -> {k + 1}: moving the robots one at a time in the order "
                    f"{list(self.robots)} passes a state that loses a required literal"
                )


def _literals(f: Formula) -> set[tuple[Atom, bool]]:
    if isinstance(f, Atom):
        return {(f, True)}
    if isinstance(f, Not) and isinstance(f.arg, Atom):
        return {(f.arg, False)}
    out: set[tuple[Atom, bool]] = set()
    for c in f.children():
        out |= _literals(c)
    return out
