"""Closed-loop flight: detect at every control tick when the world disagrees with the plan,
hover, and replan from where the drones are (``parkrangers run``; ``--no-replan`` flies the
fixed plan of :mod:`execution.rollout` instead).

Detection, after every control tick of a plan version (``docs/running.md``, "Replanning"):

* ``excursion``: a drone is more than ``tolerance_m`` outside the cells the plan allows it at
  that instant (its step's cell, or the two cells of a crossing);
* ``atom``: a monitored atom the plan's certificate relies on in the drone's current cell
  (a FULL or OCCLUDED label, an ``in`` atom its cell decides) has another value;
* ``obstacle``: the world changed (a box added by ``--add-obstacle`` or
  :meth:`Executor.add_obstacle`); the planner's world gets the box and drops exactly the
  labels and cell answers it can have made wrong (``planner.lattice.invalidate``).

A trigger starts a hover: every drone holds the position it had at that tick for
``settle_s`` of simulated time (a pushed drone comes to rest), then the planner plans from
the drones' positions for the obligation the monitor has left (``planner.ltl.obligation``),
reusing its lattice and every label still valid (``planner.replan``). The new plan is
validated (``planner.validate``) against the scene as it now is, then flown from that tick.
Without a plan the run ends ``infeasible from tick T``: the drones stay in hover and the
verdict is the monitor's. Simulated time does not advance while the planner works (a real
team would hover that long); the report gives each planning's wall time.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from envs.parallel import ParkRangersParallelEnv
from execution.analysis import compare_with_plan, relied_atoms
from execution.recorder import Recorder, active_cells
from execution.report import StopReason
from execution.rollout import (
    FlightOptions,
    RolloutResult,
    _judge,
    _make_env,
    _Pacer,
    _push,
    _report,
    _step,
    _tracker_and_pushes,
    reset_options,
)
from execution.schedule import Schedule
from execution.trajectory import build_trajectory, excursion
from planner.core.geometry import Box
from planner.ltl import Const
from planner.ltl.ast import to_text
from planner.ltl.obligation import obligation
from planner.plan import PlanStatus
from planner.replan import Replanner
from planner.scene import BoxObstacle, Scene
from planner.validate import validate_plan


@dataclass(frozen=True, slots=True, kw_only=True)
class ReplanOptions:
    """When and how the closed loop replans (module docstring).

    Attributes:
        tolerance_m: excursion outside the allowed cells that triggers a replan (m).
        settle_s: hover before planning, in simulated seconds.
        atoms: replan when a relied-upon atom contradicts the certificate.
        max_replans: replannings allowed in one run for excursions and atoms (later ones are
            ignored; an added box always replans).
    """

    tolerance_m: float = 0.5
    settle_s: float = 0.5
    atoms: bool = True
    max_replans: int = 8


class Executor:
    """Fly ``plan`` in closed loop (module docstring).

    Args:
        scene: the scene.
        plan: the first plan (a found ``parkrangers-plan/1`` dict).
        options: how to fly (:class:`execution.rollout.FlightOptions`).
        replanner: the planner to replan with (keeps its lattice and labels; default: a new
            one, which builds its lattice at the first replan).
        settings: :class:`ReplanOptions`.
        progress: called as ``progress(sim_time, duration)`` now and then.
    """

    def __init__(
        self,
        scene: Scene,
        plan: Mapping,
        *,
        options: FlightOptions | None = None,
        replanner: Replanner | None = None,
        settings: ReplanOptions | None = None,
        progress: Callable[[float, float], None] | None = None,
    ) -> None:
        self.scene, self.plan = scene, dict(plan)
        self.opts = options or FlightOptions()
        self.replanner = replanner or Replanner(scene)
        self.settings = settings or ReplanOptions()
        self.progress = progress
        self.replans: list[dict[str, Any]] = []
        self.versions: list[tuple[int, dict]] = []
        self._relied = relied_atoms(plan, scene)
        self._all_relied: dict = {k: list(v) for k, v in self._relied.items()}
        self._dropped = {"labels": 0, "cells": 0}

    def add_obstacle(self, box: Box | tuple, *, tick: int) -> None:
        """Insert a solid box (scene dims) before the control step that produces ``tick``
        (>= 1), in the simulator and, when it appears, in the planner's world.
        """
        if int(tick) < 1:
            raise ValueError(f"tick must be >= 1, got {tick}")
        box = box if isinstance(box, Box) else Box.of(*box)
        obstacles = (*self.opts.obstacles, (int(tick), box))
        self.opts = dataclasses.replace(self.opts, obstacles=obstacles)

    def run(self) -> RolloutResult:
        """Fly until the plan in force is done, a violation, a collision, no plan or the step
        budget; returns the run (its report has ``replans``).
        """
        wall0 = time.perf_counter()
        env = _make_env(self.scene, self.opts)
        try:
            env.reset(seed=self.opts.seed, options=reset_options(self.opts))
            traj = build_trajectory(
                self.plan, env.positions(), cruise=self.opts.cruise, accel=self.opts.accel
            )
            sched = Schedule(traj)
            rec = Recorder(env, sched, 1.0 / self.opts.control_hz)  # type: ignore[arg-type]
            stop = self._fly(env, rec, sched)
            outcome = _judge(env.monitor, stop, formula=self.scene.spec.formula, trace=rec.trace)
            world = env.world
        finally:
            env.close()
        outcome.wall_s = time.perf_counter() - wall0
        run = _report(
            self.scene,
            self.plan,
            rec,
            opts=self.opts,
            outcome=outcome,
            relied=self._all_relied,
            replans=self.replans,
        )
        return RolloutResult(
            run=run,
            trajectory=sched,  # type: ignore[arg-type]
            reference={r: _stack(v) for r, v in rec.reference.items()},
            attitudes={r: _stack(v) for r, v in rec.attitudes.items()},
            planned=rec.planned,
            world=world,
            versions=self.versions,
        )

    # -- the loop -----------------------------------------------------------------------------
    def _fly(self, env: ParkRangersParallelEnv, rec: Recorder, sched: Schedule) -> StopReason:
        opts, dt = self.opts, rec.dt
        tracker, by_tick = _tracker_and_pushes(env, sched, opts=opts)
        pace = _Pacer(gui=opts.gui, dt=dt, duration=sched.duration, progress=self.progress)
        settle = max(1, int(math.ceil(self.settings.settle_s / dt)))
        last = int(math.ceil((sched.duration + opts.timeout_s) / dt))
        known = len(env.scene.obstacles)
        pending: tuple[str, int, str] | None = None  # (trigger, tick, detail) while hovering
        rec.record(0)
        i = 0
        while i < last:
            i += 1
            t = (i - 1) * dt
            if not sched.hovering and sched.step_at(t + 1e-9) >= sched.steps and t >= sched.duration:
                return StopReason.COMPLETED
            if env.monitor.verdict == "VIOLATED":
                return StopReason.VIOLATION
            _push(env, by_tick.get(i, ()), rec.robots)
            _step(env, tracker, rec, tick=i)
            if rec.collisions:
                return StopReason.COLLISION
            pace(i)
            if not env.agents:
                break
            trigger = self._world_changed(env, known)
            known = len(env.scene.obstacles)
            # an added box always replans: the plan in force may cross it (max_replans bounds
            # the other triggers)
            if pending is None and (trigger or len(self.replans) < self.settings.max_replans):
                trigger = trigger or self._detect(rec, env)
                if trigger is not None:
                    sched.hover(i * dt, env.positions())
                    pending = (trigger[0], i, trigger[1])
                    last = max(last, i + settle + 1)
            if pending is not None and i >= pending[1] + settle:
                if not self._replan(env, sched, tick=i, why=pending):
                    return StopReason.INFEASIBLE
                pending = None
                if sched.hovering:  # the obligation is already met: nothing left to fly
                    return StopReason.COMPLETED
                last = int(math.ceil((sched.duration + opts.timeout_s) / dt))
        return StopReason.VIOLATION if env.monitor.verdict == "VIOLATED" else StopReason.TIMEOUT

    def _world_changed(self, env: ParkRangersParallelEnv, known: int) -> tuple[str, str] | None:
        """Boxes the environment got since the last tick, passed on to the planner's world."""
        new = [ob.box for ob in env.scene.obstacles[known:] if isinstance(ob, BoxObstacle)]
        for box in new:
            inv = self.replanner.add_obstacle(box)
            self._dropped["labels"] += inv.labels
            self._dropped["cells"] += inv.occupancy
        if not new:
            return None
        return "obstacle", ", ".join(json.dumps(box.to_json()) for box in new)

    def _detect(self, rec: Recorder, env: ParkRangersParallelEnv) -> tuple[str, str] | None:
        """The first trigger of this tick: an excursion, then a contradicted atom."""
        tol = self.settings.tolerance_m
        planned = rec.planned[-1]
        for r in rec.robots:
            e = excursion(planned[r], rec.positions[r][-1])
            if e > tol:
                return "excursion", f"{r} {e:.2f} m outside its planned cells"
        if not self.settings.atoms:
            return None
        active = {r: active_cells(planned[r], rec.positions[r][-1]) for r in rec.robots}
        vals = {a: [v] for a, v in rec.trace[-1].items()}
        first = compare_with_plan(self._relied, [active], vals)["first_failure"]
        if first is not None:
            return "atom", f"{first['atom']} is {first['observed']}, the plan relies on {first['expected']}"
        return None

    def _replan(
        self, env: ParkRangersParallelEnv, sched: Schedule, *, tick: int, why: tuple[str, int, str]
    ) -> bool:
        """Plan from the drones' positions for the monitor's obligation; fly it from ``tick``.
        False when there is no plan (the drones stay in hover).
        """
        goal = obligation(env.monitor)
        entry: dict[str, Any] = {
            "tick": tick,
            "trigger": why[0],
            "trigger_tick": why[1],
            "detail": why[2],
            "formula": to_text(goal),
            "labels_invalidated": self._dropped["labels"],
            "cells_invalidated": self._dropped["cells"],
        }
        self._dropped = {"labels": 0, "cells": 0}
        self.replans.append(entry)
        if goal == Const(True):  # nothing left to satisfy: keep hovering, the run is done
            entry.update(status="satisfied", steps=0, planning_s=0.0)
            return True
        starts = {r: [float(v) for v in p] for r, p in env.positions().items() if r in env.agents}
        entry["starts"] = starts
        rp = self.replanner.plan(formula=goal, starts=starts)
        res = rp.result
        entry.update(
            status=str(res.status.value),
            steps=len(res.cells) - 1 if res.found else None,
            labels_reused=rp.labels_reused,
            labels_recomputed=rp.labels_computed,
            label_tests=rp.label_tests,
            rounds=res.stats.rounds if res.stats else None,
            smt_s=res.stats.planning_s if res.stats else None,
            planning_s=round(rp.planning_s, 4),
        )
        if not res.found:
            # "infeasible" only when proved: a planning out of budget says so
            proved = res.status is PlanStatus.INFEASIBLE
            word = "infeasible" if proved else f"no plan ({res.status.value})"
            entry["reason"] = f"{word} from tick {tick}: {res.reason}"
            return False
        plan = res.to_json()
        t0 = time.perf_counter()
        reasons = validate_plan(rp.scene, plan)
        entry["validation_s"] = round(time.perf_counter() - t0, 4)
        if reasons:  # never fly a plan the validator rejects
            entry.update(status="invalid", reason="; ".join(reasons))
            return False
        traj = build_trajectory(plan, env.positions(), cruise=self.opts.cruise, accel=self.opts.accel)
        sched.fly(tick / self.opts.control_hz, traj)
        self.versions.append((tick, plan))
        self._relied = relied_atoms(plan, rp.scene)
        for k, v in self._relied.items():
            bucket = self._all_relied.setdefault(k, [])
            bucket.extend(x for x in v if x not in bucket)
        return True


def _stack(rows: list) -> np.ndarray:
    return np.asarray(rows, dtype=np.float64)


def fly_closed_loop(
    scene: Scene,
    plan: Mapping,
    *,
    replanner: Replanner | None = None,
    settings: ReplanOptions | None = None,
    progress: Callable[[float, float], None] | None = None,
    **overrides: Any,
) -> RolloutResult:
    """:class:`Executor` in one call (``overrides``: :class:`FlightOptions` fields)."""
    opts = dataclasses.replace(FlightOptions(), **overrides)
    ex = Executor(scene, plan, options=opts, replanner=replanner, settings=settings, progress=progress)
    return ex.run()



