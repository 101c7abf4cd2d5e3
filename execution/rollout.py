"""Fly a plan in the PettingZoo environment and build the run report.

The team follows :mod:`execution.trajectory` (one robot at a time per plan step) through
:mod:`execution.tracking`; the environment's run-time monitor gives the verdict. The steps:
make the environment, fly tick by tick while recording (:class:`Recorder`), then judge the
trace (verdict, violation tick and blamed atoms, cell excursions, plan comparison) and build
the :class:`~execution.report.RunReport`. The run stops
when the last plan step is reached (``completed``), at a permanent violation (``violation``), at
a collision (``collision``) or when the step budget runs out (``timeout``). On completion the
verdict is the monitor's finite-trace value of the whole trace (``Monitor.finish``).

Faults: ``wind`` (the environment's seeded gusts, m/s^2) and pushes: at control tick ``STEP``
the named drones (all by default) are displaced by ``(DX, DY[, DZ])`` m just before the physics
step that produces tick ``STEP``, so the monitor sees the displaced drone at that tick.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import envs
from envs.parallel import ParkRangersParallelEnv
from execution.analysis import blame, compare_with_plan, relied_atoms
from execution.faults import Push
from execution.report import RunDetails, RunReport
from execution.tracking import Tracker
from execution.trajectory import Trajectory, box_distance, build_trajectory
from planner.core.geometry import Box
from planner.ltl import Monitor, parse
from planner.scene import Scene
from planner.world import World


@dataclass(slots=True, kw_only=True)
class RolloutResult:
    """A finished run.

    Attributes:
        run: the typed run report (:class:`execution.report.RunReport`).
        trajectory: the reference the team followed.
        reference: robot -> (n, d) float64 reference positions per tick.
        attitudes: robot -> (n, 4) float64 quaternions (x, y, z, w) per tick.
        planned: per tick, robot -> the planned cells at that instant.
        world: the environment's ``planner.world.World`` (for lines of sight).
    """

    run: RunReport
    trajectory: Trajectory
    reference: dict[str, np.ndarray]
    attitudes: dict[str, np.ndarray]
    planned: list[dict[str, tuple[Box, ...]]] = field(repr=False)
    world: World | None = field(default=None, repr=False)

    @property
    def report(self) -> dict:
        """The ``parkrangers-run/1`` JSON object of :attr:`run`."""
        return self.run.to_json()


@dataclass(slots=True, kw_only=True)
class FlightOptions:
    """How to fly: seed, faults, controller and monitor settings (see :func:`rollout`)."""

    seed: int = 0
    wind: float = 0.0
    pushes: Sequence[Push] = ()
    gui: bool = False
    action_type: str = "velocity"
    control_hz: int = 48
    cruise: float = 2.0
    kp: float = 0.3
    accel: float = 1.5
    monitor_rays: int = 64
    timeout_s: float = 30.0


@dataclass(slots=True)
class Recorder:
    """Everything the report needs, recorded at every monitor tick.

    Args:
        env: the running environment (its ``unwrapped`` hooks are read).
        traj: the reference trajectory.
        dt: the control period in s.
    """

    env: ParkRangersParallelEnv
    traj: Trajectory
    dt: float
    robots: list[str] = field(init=False)
    ticks: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    planned: list[dict[str, tuple[Box, ...]]] = field(default_factory=list)
    positions: dict[str, list[list[float]]] = field(init=False)
    reference: dict[str, list[np.ndarray]] = field(init=False)
    attitudes: dict[str, list[np.ndarray]] = field(init=False)
    atoms: dict[str, list[bool | None]] = field(init=False)
    trace: list[dict[str, bool | None]] = field(default_factory=list)
    collisions: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.robots = list(self.env.possible_agents)
        self.positions = {r: [] for r in self.robots}
        self.reference = {r: [] for r in self.robots}
        self.attitudes = {r: [] for r in self.robots}
        self.atoms = {a: [] for a in self.env.atom_monitor.texts}

    def record(self, i: int) -> None:
        """Record tick ``i``: positions, references, attitudes, planned cells and atom values."""
        u, traj = self.env, self.traj
        t = i * self.dt
        pos = u.positions()
        self.ticks.append(round(t, 6))
        self.steps.append(traj.step_at(t + 1e-9))
        row = {}
        for r in self.robots:
            ref = traj.reference(r, t + 1e-9)
            row[r] = ref.cells
            self.positions[r].append([round(float(v), 5) for v in pos[r]])
            self.reference[r].append(ref.position)
            self.attitudes[r].append(np.asarray(u.drone_state(r).quat, dtype=np.float64))
        self.planned.append(row)
        vals = dict(u.atom_values)
        self.trace.append(vals)
        for a in self.atoms:
            self.atoms[a].append(vals.get(a))


def _active(cells: Sequence[Box], p) -> tuple[Box, ...]:
    """The planned cells that contain p, or the nearest one."""
    d = [box_distance(c, p) for c in cells]
    inside = tuple(c for c, v in zip(cells, d) if v == 0.0)
    return inside or (cells[int(np.argmin(d))],)


def rollout(
    scene: Scene,
    plan: Mapping,
    *,
    options: FlightOptions | None = None,
    progress: Callable[[float, float], None] | None = None,
    **overrides: Any,
) -> RolloutResult:
    """Fly ``plan`` in ``scene`` and return the report (see the module docstring).

    Args:
        scene: the scene.
        plan: a found ``parkrangers-plan/1`` dict.
        options: how to fly (default: :class:`FlightOptions` defaults).
        progress: called as ``progress(sim_time, duration)`` now and then.
        **overrides: :class:`FlightOptions` fields replacing those of ``options``: ``seed``
            (environment seed: gusts, monitor
            rays), ``wind`` (gust strength in m/s^2, 0 = calm), ``pushes`` (displacement
            faults), ``gui`` (open the PyBullet GUI, paced in real time), ``action_type``
            (``velocity``: feed-forward + P, or ``waypoint``), ``control_hz`` (control and
            monitor rate), ``cruise`` (m/s), ``kp`` (1/s, velocity law gain), ``accel``
            (m/s^2, reference limit), ``monitor_rays`` (rays per ``visible(x, R)``),
            ``timeout_s`` (sim seconds allowed beyond the trajectory's duration).
    """
    opts = dataclasses.replace(options or FlightOptions(), **overrides)
    wall0 = time.perf_counter()
    env = _make_env(scene, opts)
    try:
        env.reset(seed=opts.seed)
        traj = build_trajectory(plan, env.positions(), cruise=opts.cruise, accel=opts.accel)
        rec = Recorder(env, traj, 1.0 / opts.control_hz)
        stop = _fly(env, rec, opts, progress)
        monitor = env.monitor
        early = monitor.verdict.value  # permanent verdicts are decided at a tick
        verdict = monitor.finish().value if stop == "completed" else early
        world = env.world
    finally:
        env.close()
    outcome = _Outcome(
        stop=stop,
        verdict=verdict,
        presumably=bool(getattr(monitor, "presumably", verdict == "SATISFIED")),
        wall_s=time.perf_counter() - wall0,
    )
    outcome.violation_tick, outcome.blamed = _violation(
        monitor, verdict, early, formula=scene.spec.formula, trace=rec.trace
    )
    run = _report(scene, plan, rec, opts=opts, outcome=outcome)
    return RolloutResult(
        run=run,
        trajectory=traj,
        reference={r: np.asarray(v, dtype=np.float64) for r, v in rec.reference.items()},
        attitudes={r: np.asarray(v, dtype=np.float64) for r, v in rec.attitudes.items()},
        planned=rec.planned,
        world=world,
    )


def _make_env(scene: Scene, opts: FlightOptions) -> ParkRangersParallelEnv:
    return envs.parallel_env(
        scene=scene,
        action_type=opts.action_type,
        control_hz=opts.control_hz,
        seed=opts.seed,
        wind=opts.wind,
        vmax=opts.cruise * 1.5,
        monitor_rays=opts.monitor_rays,
        max_steps=10**9,
        render_mode="human" if opts.gui else None,
    )


def _fly(
    env: ParkRangersParallelEnv,
    rec: Recorder,
    opts: FlightOptions,
    progress: Callable[[float, float], None] | None,
) -> str:
    """Fly tick by tick until the plan is done, violated, a collision or the step budget;
    returns the stop reason.
    """
    traj, dt, robots = rec.traj, rec.dt, rec.robots
    tracker = Tracker(
        traj,
        action_type=opts.action_type,
        spaces={a: env.action_space(a) for a in env.possible_agents},
        kp=opts.kp,
    )
    max_ticks = int(math.ceil((traj.duration + opts.timeout_s) / dt))
    by_tick: dict[int, list[Push]] = {}
    for push in opts.pushes:
        by_tick.setdefault(push.tick, []).append(push)
    stop = "timeout"
    rec.record(0)
    last_progress = last_tick = time.perf_counter()
    for i in range(1, max_ticks + 1):
        t = (i - 1) * dt
        if traj.step_at(t + 1e-9) >= traj.steps and t >= traj.duration:
            stop = "completed"
            break
        if env.monitor.verdict.value == "VIOLATED":
            stop = "violation"
            break
        for push in by_tick.get(i, ()):
            for r in push.robots or robots:
                if r in env.agents:
                    env.push(r, np.asarray(push.delta))
        pos = env.positions()
        actions = {a: tracker.action(a, t, pos[a], dt=dt) for a in env.agents}
        infos = env.step(actions)[4]
        rec.record(i)
        for a, info in infos.items():
            if info.get("collision"):
                rec.collisions.append({"tick": i, "robot": a, "with": str(info["collision"])})
        if rec.collisions:
            stop = "collision"
            break
        if opts.gui:  # pace the GUI in real time
            time.sleep(max(0.0, dt - (time.perf_counter() - last_tick)))
            last_tick = time.perf_counter()
        if progress is not None and time.perf_counter() - last_progress > 0.5:
            progress(i * dt, traj.duration)
            last_progress = time.perf_counter()
        if not env.agents:
            break
    if stop == "timeout" and env.monitor.verdict.value == "VIOLATED":
        stop = "violation"
    return stop


def _violation(
    monitor: Monitor, verdict: str, early: str, *, formula: str, trace: list[dict]
) -> tuple[int | None, list[str]]:
    """(violation tick, blamed atoms) of a VIOLATED run; (None, []) otherwise."""
    if verdict != "VIOLATED":
        return None, []
    final = early != "VIOLATED"  # violated only by the end of the trace (e.g. F never met)
    decided = monitor.decided_at
    tick = len(trace) - 1 if final or decided is None else int(decided)
    return tick, blame(parse(formula), trace, tick, final=final)


def _excursions(
    rec: Recorder,
) -> tuple[dict[str, float], list[float], list[dict[str, tuple[Box, ...]]]]:
    """Per robot the largest distance outside its planned cells, per tick the worst robot's,
    and per tick the planned cells each robot is in (or nearest to).
    """
    exc = {r: 0.0 for r in rec.robots}
    series = []
    active = []
    for i in range(len(rec.ticks)):
        row = {}
        worst = 0.0
        for r in rec.robots:
            cells = rec.planned[i][r]
            p = rec.positions[r][i]
            e = min(box_distance(c, p) for c in cells)
            exc[r] = max(exc[r], e)
            worst = max(worst, e)
            row[r] = _active(cells, p)
        active.append(row)
        series.append(round(worst, 5))
    return exc, series, active


@dataclass(slots=True, kw_only=True)
class _Outcome:
    """How a flight ended: stop reason, verdict, violation and wall-clock time."""

    stop: str
    verdict: str
    presumably: bool
    wall_s: float
    violation_tick: int | None = None
    blamed: list[str] = field(default_factory=list)


def _report(
    scene: Scene, plan: Mapping, rec: Recorder, *, opts: FlightOptions, outcome: _Outcome
) -> RunReport:
    """The run report of a recorded flight."""
    exc, series, active = _excursions(rec)
    return RunReport(
        scene=scene.name,
        formula=scene.spec.formula,
        verdict=outcome.verdict,
        violation_tick=outcome.violation_tick,
        collisions=rec.collisions,
        sim_time_s=round(rec.ticks[-1], 6),
        wall_time_s=round(outcome.wall_s, 3),
        max_cell_excursion_m=round(max(exc.values(), default=0.0), 5),
        ticks=rec.ticks,
        trajectory=rec.positions,
        atoms=rec.atoms,
        plan_step=rec.steps,
        details=RunDetails(
            plan_steps=rec.traj.steps,
            steps_reached=rec.steps[-1],
            stop_reason=outcome.stop,
            presumably=outcome.presumably,
            violation_atom=outcome.blamed[0] if outcome.blamed else None,
            violation_atoms=outcome.blamed,
            cell_excursion_m={r: round(v, 5) for r, v in exc.items()},
            excursion_m=series,
            plan_comparison=compare_with_plan(relied_atoms(plan, scene), active, rec.atoms),
            seed=opts.seed,
            control_hz=opts.control_hz,
            faults={"wind": opts.wind, "push": [p.to_json() for p in opts.pushes]},
        ),
    )


def fly(scene: Scene, plan: Mapping, **overrides: Any) -> dict:
    """Fly ``plan`` and return just the run report (``overrides`` as for :func:`rollout`)."""
    return rollout(scene, plan, **overrides).report
