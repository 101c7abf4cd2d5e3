"""Fly a plan in the PettingZoo environment and build the run report.

The team follows :mod:`execution.trajectory` (one robot at a time per plan step) through
:mod:`execution.tracking`; the environment's run-time monitor gives the verdict. The steps:
make the environment, fly tick by tick while recording (:mod:`execution.recorder`), then
judge the trace (verdict, violation tick and blamed atoms, cell excursions, plan comparison)
and build the :class:`~execution.report.RunReport`. The run stops when the last plan step is
reached (``completed``), at a permanent violation (``violation``), at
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
from execution.recorder import Recorder, excursions
from execution.report import RunDetails, RunReport, StopReason
from execution.tracking import Tracker
from execution.trajectory import Trajectory, build_trajectory
from planner.core.geometry import Box
from planner.ltl import Monitor, Verdict, parse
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
        versions: (tick, plan) of every plan flown after the first (closed loop only).
    """

    run: RunReport
    trajectory: Trajectory
    reference: dict[str, np.ndarray]
    attitudes: dict[str, np.ndarray]
    planned: list[dict[str, tuple[Box, ...]]] = field(repr=False)
    world: World | None = field(default=None, repr=False)
    versions: list[tuple[int, dict]] = field(default_factory=list, repr=False)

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
    dynamics: str = "pybullet"
    obstacles: Sequence[tuple[int, Box]] = ()  # (tick, box): inserted before that tick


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
            ``timeout_s`` (sim seconds allowed beyond the trajectory's duration),
            ``dynamics`` (``pybullet`` or the point-mass ``kinematic``).
    """
    opts = dataclasses.replace(options or FlightOptions(), **overrides)
    wall0 = time.perf_counter()
    rec, outcome, world = _flight(scene, plan, opts, progress=progress)
    outcome.wall_s = time.perf_counter() - wall0
    return RolloutResult(
        run=_report(scene, plan, rec, opts=opts, outcome=outcome),
        trajectory=rec.traj,
        reference={r: np.asarray(v, dtype=np.float64) for r, v in rec.reference.items()},
        attitudes={r: np.asarray(v, dtype=np.float64) for r, v in rec.attitudes.items()},
        planned=rec.planned,
        world=world,
    )


def _flight(
    scene: Scene,
    plan: Mapping,
    opts: FlightOptions,
    *,
    progress: Callable[[float, float], None] | None,
) -> tuple[Recorder, _Outcome, World]:
    """Make the environment, fly the plan through it and judge the trace; closes the env."""
    env = _make_env(scene, opts)
    try:
        env.reset(seed=opts.seed, options=reset_options(opts))
        traj = build_trajectory(plan, env.positions(), cruise=opts.cruise, accel=opts.accel)
        rec = Recorder(env, traj, 1.0 / opts.control_hz)
        stop = _fly(env, rec, opts=opts, progress=progress)
        outcome = _judge(env.monitor, stop, formula=scene.spec.formula, trace=rec.trace)
        return rec, outcome, env.world
    finally:
        env.close()


def reset_options(opts: FlightOptions) -> dict:
    """The environment's ``reset`` options of a flight: the boxes added at run time."""
    return {"add_obstacles": [(tick, box) for tick, box in opts.obstacles]}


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
        dynamics=opts.dynamics,
    )


def _tracker_and_pushes(
    env: ParkRangersParallelEnv, path: Any, *, opts: FlightOptions
) -> tuple[Tracker, dict[int, list[Push]]]:
    """The tracker following ``path`` (a trajectory or a schedule of them) and the pushes of
    ``opts`` by tick.
    """
    tracker = Tracker(
        path,
        action_type=opts.action_type,
        spaces={a: env.action_space(a) for a in env.possible_agents},
        kp=opts.kp,
    )
    by_tick: dict[int, list[Push]] = {}
    for push in opts.pushes:
        by_tick.setdefault(push.tick, []).append(push)
    return tracker, by_tick


def _fly(
    env: ParkRangersParallelEnv,
    rec: Recorder,
    *,
    opts: FlightOptions,
    progress: Callable[[float, float], None] | None,
) -> StopReason:
    """Fly tick by tick until the plan is done, violated, a collision or the step budget;
    returns the stop reason.
    """
    traj, dt = rec.traj, rec.dt
    tracker, by_tick = _tracker_and_pushes(env, traj, opts=opts)
    pace = _Pacer(gui=opts.gui, dt=dt, duration=traj.duration, progress=progress)
    stop = StopReason.TIMEOUT
    rec.record(0)
    for i in range(1, int(math.ceil((traj.duration + opts.timeout_s) / dt)) + 1):
        t = (i - 1) * dt
        if traj.step_at(t + 1e-9) >= traj.steps and t >= traj.duration:
            stop = StopReason.COMPLETED
            break
        if env.monitor.verdict.value == Verdict.VIOLATED:
            stop = StopReason.VIOLATION
            break
        _push(env, by_tick.get(i, ()), rec.robots)
        _step(env, tracker, rec, tick=i)
        if rec.collisions:
            stop = StopReason.COLLISION
            break
        pace(i)
        if not env.agents:
            break
    if stop is StopReason.TIMEOUT and env.monitor.verdict.value == Verdict.VIOLATED:
        stop = StopReason.VIOLATION
    return stop


def _push(env: ParkRangersParallelEnv, pushes: Sequence[Push], robots: list[str]) -> None:
    """Apply the displacement faults of this tick (to the named drones, else to all)."""
    for push in pushes:
        for r in push.robots or robots:
            if r in env.agents:
                env.push(r, np.asarray(push.delta))


def _step(env: ParkRangersParallelEnv, tracker: Tracker, rec: Recorder, *, tick: int) -> None:
    """One control step of every drone; records the tick and its collisions."""
    dt = rec.dt
    pos = env.positions()
    t = (tick - 1) * dt
    actions = {a: tracker.action(a, t, pos[a], dt=dt) for a in env.agents}
    infos = env.step(actions)[4]
    rec.record(tick)
    for a, info in infos.items():
        if info.get("collision"):
            rec.collisions.append({"tick": tick, "robot": a, "with": str(info["collision"])})


@dataclass(slots=True, kw_only=True)
class _Pacer:
    """After each tick: pace the GUI in real time, call ``progress`` every 0.5 s of wall time."""

    gui: bool
    dt: float
    duration: float
    progress: Callable[[float, float], None] | None
    last_tick: float = field(default_factory=time.perf_counter)
    last_progress: float = field(default_factory=time.perf_counter)

    def __call__(self, tick: int) -> None:
        if self.gui:
            time.sleep(max(0.0, self.dt - (time.perf_counter() - self.last_tick)))
            self.last_tick = time.perf_counter()
        if self.progress is not None and time.perf_counter() - self.last_progress > 0.5:
            self.progress(tick * self.dt, self.duration)
            self.last_progress = time.perf_counter()


def _judge(monitor: Monitor, stop: StopReason, *, formula: str, trace: list[dict]) -> _Outcome:
    """The verdict (the monitor's finite-trace value when the plan was completed), the
    violation tick and the blamed atoms.
    """
    early = Verdict(monitor.verdict.value)  # permanent verdicts are decided at a tick
    verdict = Verdict(monitor.finish().value) if stop is StopReason.COMPLETED else early
    tick, blamed = _violation(monitor, verdict, early, formula=formula, trace=trace)
    return _Outcome(
        stop=stop,
        verdict=verdict,
        presumably=bool(getattr(monitor, "presumably", verdict == Verdict.SATISFIED)),
        violation_tick=tick,
        blamed=blamed,
    )


def _violation(
    monitor: Monitor, verdict: Verdict, early: Verdict, *, formula: str, trace: list[dict]
) -> tuple[int | None, list[str]]:
    """(violation tick, blamed atoms) of a VIOLATED run; (None, []) otherwise."""
    if verdict is not Verdict.VIOLATED:
        return None, []
    final = early is not Verdict.VIOLATED  # violated only by the end of the trace (F never met)
    decided = monitor.decided_at
    tick = len(trace) - 1 if final or decided is None else int(decided)
    return tick, blame(parse(formula), trace, tick, final=final)


@dataclass(slots=True, kw_only=True)
class _Outcome:
    """How a flight ended: stop reason, verdict, violation and wall-clock time."""

    stop: StopReason
    verdict: Verdict
    presumably: bool
    wall_s: float = 0.0
    violation_tick: int | None = None
    blamed: list[str] = field(default_factory=list)


def _report(
    scene: Scene,
    plan: Mapping,
    rec: Recorder,
    *,
    opts: FlightOptions,
    outcome: _Outcome,
    relied: Mapping | None = None,
    replans: Sequence[dict] | None = None,
) -> RunReport:
    """The run report of a recorded flight (``relied``: the atoms every plan version relied
    on, default the plan's; ``replans``: the closed loop's, ``execution.closed_loop``).
    """
    exc, series, active = excursions(rec)
    relied = relied_atoms(plan, scene) if relied is None else relied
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
            plan_comparison=compare_with_plan(relied, active, rec.atoms),
            seed=opts.seed,
            control_hz=opts.control_hz,
            faults=faults_json(opts),
            replans=None if replans is None else list(replans),
        ),
    )


def faults_json(opts: FlightOptions) -> dict[str, Any]:
    """The report's ``faults``: wind, pushes and (when there are any) the added obstacles."""
    out: dict[str, Any] = {"wind": opts.wind, "push": [p.to_json() for p in opts.pushes]}
    if opts.obstacles:
        out["add_obstacle"] = [{"tick": t, **b.to_json()} for t, b in opts.obstacles]
    return out


def fly(scene: Scene, plan: Mapping, **overrides: Any) -> dict:
    """Fly ``plan`` and return just the run report (``overrides`` as for :func:`rollout`)."""
    return rollout(scene, plan, **overrides).report
