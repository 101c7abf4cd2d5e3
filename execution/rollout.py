"""Fly a plan in the PettingZoo environment and build the run report.

The team follows :mod:`execution.trajectory` (one robot at a time per plan step) through
:mod:`execution.tracking`; the environment's run-time monitor gives the verdict. The run stops
when the last plan step is reached (``completed``), at a permanent violation (``violation``), at
a collision (``collision``) or when the step budget runs out (``timeout``). On completion the
verdict is the monitor's finite-trace value of the whole trace (``Monitor.finish``).

Faults: ``wind`` (the environment's seeded gusts, m/s^2) and pushes: at control tick ``STEP``
the named drones (all by default) are displaced by ``(DX, DY[, DZ])`` m just before the physics
step that produces tick ``STEP``, so the monitor sees the displaced drone at that tick.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from execution import report as rpt
from execution.tracking import Tracker
from execution.trajectory import Trajectory, box_distance, build_trajectory
from planner.core.errors import InputError
from planner.core.geometry import Box
from planner.scene import Scene

_PUSH = re.compile(r"^\s*(\d+)\s*:\s*([^@]+?)\s*(?:@\s*([A-Za-z0-9_,\- ]+))?\s*$")


@dataclass(frozen=True, slots=True, kw_only=True)
class Push:
    """Displace ``robots`` (None = every robot) by ``delta`` (scene dims, m) at control ``tick``."""

    tick: int
    delta: tuple[float, ...]
    robots: tuple[str, ...] | None = None

    def to_json(self) -> dict:
        return {"tick": self.tick, "delta": list(self.delta), "robots": list(self.robots or [])}


def parse_push(text: str, *, dims: int, robots: Sequence[str]) -> Push:
    """Parse ``STEP:DX,DY,DZ[@robot[,robot...]]`` (``DX,DY`` in a 2D scene).

    Raises:
        InputError: naming ``--push`` and the value.
    """

    def bad(what: str) -> InputError:
        return InputError(f"{what}, got {text!r}", field="--push")

    m = _PUSH.match(text)
    if not m:
        raise bad(f"must be STEP:{'DX,DY' if dims == 2 else 'DX,DY,DZ'}[@robot]")
    try:
        delta = tuple(float(v) for v in m.group(2).split(","))
    except ValueError:
        raise bad("the displacement must be numbers") from None
    if len(delta) != dims:
        raise bad(f"the displacement must have {dims} components in this {dims}D scene")
    if not all(math.isfinite(v) for v in delta):
        raise bad("the displacement must be finite")
    tick = int(m.group(1))
    if tick < 1:
        raise bad("STEP must be a control tick >= 1")
    names = None
    if m.group(3):
        names = tuple(n.strip() for n in m.group(3).split(",") if n.strip())
        unknown = [n for n in names if n not in robots]
        if unknown or not names:
            raise bad(f"unknown robot {unknown[0] if unknown else ''!r} (robots: {list(robots)})")
    return Push(tick=tick, delta=delta, robots=names)


@dataclass(slots=True, kw_only=True)
class RolloutResult:
    """A finished run.

    Attributes:
        report: the ``parkrangers-run/1`` dict (see :mod:`execution.report`).
        trajectory: the reference the team followed.
        reference: robot -> (n, d) float64 reference positions per tick.
        attitudes: robot -> (n, 4) float64 quaternions (x, y, z, w) per tick.
        planned: per tick, robot -> the planned cells at that instant.
        world: the environment's ``planner.world.World`` (for lines of sight).
    """

    report: dict
    trajectory: Trajectory
    reference: dict[str, np.ndarray]
    attitudes: dict[str, np.ndarray]
    planned: list[dict[str, tuple[Box, ...]]] = field(repr=False)
    world: object = field(default=None, repr=False)


def _active(cells: Sequence[Box], p) -> tuple[Box, ...]:
    """The planned cells that contain p, or the nearest one."""
    d = [box_distance(c, p) for c in cells]
    inside = tuple(c for c, v in zip(cells, d) if v == 0.0)
    return inside or (cells[int(np.argmin(d))],)


def rollout(
    scene: Scene,
    plan: Mapping,
    *,
    seed: int = 0,
    wind: float = 0.0,
    pushes: Sequence[Push] = (),
    gui: bool = False,
    action_type: str = "velocity",
    control_hz: int = 48,
    cruise: float = 2.0,
    kp: float = 0.3,
    accel: float = 1.5,
    monitor_rays: int = 64,
    timeout_s: float = 30.0,
    progress: Callable[[float, float], None] | None = None,
) -> RolloutResult:
    """Fly ``plan`` in ``scene`` and return the report (see the module docstring).

    Args:
        scene: the scene.
        plan: a found ``parkrangers-plan/1`` dict.
        seed: environment seed (wind gusts, monitor ray sampling).
        wind: gust strength in m/s^2 (0 = calm).
        pushes: displacement faults.
        gui: open the PyBullet GUI and pace the run in real time.
        action_type: ``velocity`` (feed-forward + P) or ``waypoint``.
        control_hz: control and monitor rate in Hz.
        cruise: cruise speed in m/s.
        kp: position gain of the velocity law in 1/s.
        accel: acceleration limit of the reference in m/s^2.
        monitor_rays: sampled rays per ``visible(x, R)`` evaluation.
        timeout_s: sim seconds allowed beyond the trajectory's duration.
        progress: called as ``progress(sim_time, duration)`` now and then.
    """
    import envs

    wall0 = time.perf_counter()
    formula_text = scene.spec.formula
    dt = 1.0 / control_hz
    env = envs.parallel_env(
        scene=scene,
        action_type=action_type,
        control_hz=control_hz,
        seed=seed,
        wind=wind,
        vmax=cruise * 1.5,
        monitor_rays=monitor_rays,
        max_steps=10**9,
        render_mode="human" if gui else None,
    )
    try:
        u = env.unwrapped
        _, infos = env.reset(seed=seed)
        starts = u.positions()
        traj = build_trajectory(plan, starts, cruise=cruise, accel=accel)
        tracker = Tracker(
            traj,
            action_type=action_type,
            spaces={a: env.action_space(a) for a in env.possible_agents},
            kp=kp,
        )
        robots = list(env.possible_agents)
        max_ticks = int(math.ceil((traj.duration + timeout_s) / dt))
        by_tick: dict[int, list[Push]] = {}
        for push in pushes:
            by_tick.setdefault(push.tick, []).append(push)
        ticks, steps, planned = [], [], []
        traj_pts: dict[str, list] = {r: [] for r in robots}
        ref_pts: dict[str, list] = {r: [] for r in robots}
        quats: dict[str, list] = {r: [] for r in robots}
        atoms: dict[str, list] = {a: [] for a in u.atom_monitor.texts}
        trace: list[dict] = []
        collisions: list[dict] = []
        stop = "timeout"

        def record(i: int) -> None:
            t = i * dt
            pos = u.positions()
            ticks.append(round(t, 6))
            steps.append(traj.step_at(t + 1e-9))
            row = {}
            for r in robots:
                ref = traj.reference(r, t + 1e-9)
                row[r] = ref.cells
                traj_pts[r].append([round(float(v), 5) for v in pos[r]])
                ref_pts[r].append(ref.position)
                quats[r].append(np.asarray(u.drone_state(r).quat, dtype=np.float64))
            planned.append(row)
            vals = dict(u.atom_values)
            trace.append(vals)
            for a in atoms:
                atoms[a].append(vals.get(a))

        record(0)
        last_progress = last_tick = time.perf_counter()
        for i in range(1, max_ticks + 1):
            t = (i - 1) * dt
            if traj.step_at(t + 1e-9) >= traj.steps and t >= traj.duration:
                stop = "completed"
                break
            if u.monitor.verdict.value == "VIOLATED":
                stop = "violation"
                break
            for push in by_tick.get(i, ()):
                for r in push.robots or robots:
                    if r in env.agents:
                        u.push(r, np.asarray(push.delta))
            pos = u.positions()
            actions = {a: tracker.action(a, t, pos[a], dt=dt) for a in env.agents}
            infos = env.step(actions)[4]
            record(i)
            for a, info in infos.items():
                if info.get("collision"):
                    collisions.append({"tick": i, "robot": a, "with": str(info["collision"])})
            if collisions:
                stop = "collision"
                break
            if gui:  # pace the GUI in real time
                time.sleep(max(0.0, dt - (time.perf_counter() - last_tick)))
                last_tick = time.perf_counter()
            if progress is not None and time.perf_counter() - last_progress > 0.5:
                progress(i * dt, traj.duration)
                last_progress = time.perf_counter()
            if not env.agents:
                break
        else:
            stop = "timeout"
        if stop == "timeout" and u.monitor.verdict.value == "VIOLATED":
            stop = "violation"
        monitor = u.monitor
        early = monitor.verdict.value  # permanent verdicts are decided at a tick
        verdict = monitor.finish().value if stop == "completed" else early
        world = u.world
    finally:
        env.close()

    n = len(ticks)
    violation_tick = None
    blamed: list[str] = []
    if verdict == "VIOLATED":
        final = early != "VIOLATED"  # violated only by the end of the trace (e.g. F never met)
        decided = monitor.decided_at
        violation_tick = n - 1 if final or decided is None else int(decided)
        blamed = rpt.blame(monitor_formula(formula_text), trace, violation_tick, final=final)
    exc = {r: 0.0 for r in robots}
    series = []
    active = []
    for i in range(n):
        row = {}
        worst = 0.0
        for r in robots:
            cells = planned[i][r]
            p = traj_pts[r][i]
            e = min(box_distance(c, p) for c in cells)
            exc[r] = max(exc[r], e)
            worst = max(worst, e)
            row[r] = _active(cells, p)
        active.append(row)
        series.append(round(worst, 5))
    comparison = rpt.compare_with_plan(rpt.relied_atoms(plan, scene), active, atoms)
    report = {
        "format": rpt.FORMAT,
        "scene": scene.name,
        "formula": formula_text,
        "verdict": verdict,
        "violation_tick": violation_tick,
        "collisions": collisions,
        "sim_time_s": round(ticks[-1], 6),
        "wall_time_s": round(time.perf_counter() - wall0, 3),
        "max_cell_excursion_m": round(max(exc.values(), default=0.0), 5),
        "ticks": ticks,
        "trajectory": traj_pts,
        "atoms": atoms,
        "plan_step": steps,
        "plan_steps": traj.steps,
        "steps_reached": steps[-1],
        "stop_reason": stop,
        "presumably": bool(getattr(monitor, "presumably", verdict == "SATISFIED")),
        "violation_atom": blamed[0] if blamed else None,
        "violation_atoms": blamed,
        "cell_excursion_m": {r: round(v, 5) for r, v in exc.items()},
        "excursion_m": series,
        "plan_comparison": comparison,
        "seed": seed,
        "control_hz": control_hz,
        "faults": {"wind": wind, "push": [p.to_json() for p in pushes]},
    }
    return RolloutResult(
        report=report,
        trajectory=traj,
        reference={r: np.asarray(v, dtype=np.float64) for r, v in ref_pts.items()},
        attitudes={r: np.asarray(v, dtype=np.float64) for r, v in quats.items()},
        planned=planned,
        world=world,
    )


def monitor_formula(text: str):
    """The parsed formula the run's monitor checks."""
    from planner.ltl import parse

    return parse(text)


def fly(scene: Scene, plan: Mapping, **options) -> dict:
    """Fly ``plan`` and return just the run report (``options`` as for :func:`rollout`)."""
    return rollout(scene, plan, **options).report
