"""``parkrangers bench --env``: control steps per second of the drone environment.

For 1, 2, 4, 8 and 16 drones on both paper scenes: ``envs.parallel_env`` at the defaults
(240 Hz physics, 48 Hz control, velocity actions, 64 monitor rays) with every spec atom
monitored and with the formula ``true`` (no monitor), in PyBullet and in the point-mass
``kinematic`` dynamics, beside raw PyBullet stepping of as many Crazyflie bodies in the same
world (no env, no forces, gravity off) measured in the same run, and the same bodies hovering
(gravity on, each drone's hover rotor forces and yaw torque applied before every step: the
PyBullet calls the env makes, without its Python control, monitor or observations). Teams: the scene's robots,
then extra drones on a 2 m grid ring around the first one; the wildlife count monitors
``G !visible(d,R) & F visible(d,G)`` per drone, the industrial survey ``F (every region
fully seen by some drone)`` (one ``visible(d, G)`` atom per drone and region). Gentle random
velocity commands (0.3 m/s std, drawn before the timed steps), 10 warm-up steps. Then ``envs.vector_env`` with N = 1 and 2
copies of the Gymnasium form (the scene's own team and formula), in env steps per wall
second (the copies run in child processes, whose CPU time this process does not see). Rates are per second of this process's
CPU time (``time.process_time``; the machine may be shared) with wall time in brackets;
"x real time" is the simulated time per second.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p

import envs
from envs.quadrotor import GRAVITY, HOVER_RPM, Quadrotor, set_team_rpm
from envs.world_bodies import build_bodies, connect
from planner.core.errors import InputError
from planner.scene import Robot, Scene, load_scene
from planner.world import World

REPO = Path(__file__).resolve().parents[1]
SCENES = ("scenes/wildlife_count.toml", "scenes/industrial_survey.toml")
TEAMS = (1, 2, 4, 8, 16)
CONTROL_HZ, PHYSICS_HZ = 48, 240


def team_scene(scene: Scene, n: int, *, monitored: bool = True) -> Scene:
    """``scene`` with ``n`` drones (its robots first, then a 2 m grid ring around the first)
    and the benchmark formula (``true`` when not ``monitored``).
    """
    world = World(scene)
    base = scene.robots[0]
    robots = list(scene.robots[:n])
    taken = [np.asarray(r.start, dtype=float) for r in robots]
    ring = [
        (i, j)
        for r in range(1, 6)
        for i in range(-r, r + 1)
        for j in range(-r, r + 1)
        if max(abs(i), abs(j)) == r
    ]
    for k, (i, j) in enumerate(ring):
        if len(robots) >= n:
            break
        start = np.asarray(base.start, dtype=float)
        start[:2] += (2.0 * i, 2.0 * j)
        if world.contains(start[None])[0] or not scene.bounds.contains_point(start):
            continue
        if any(np.linalg.norm(start - t) < 1.0 for t in taken):
            continue
        taken.append(start)
        robots.append(Robot(name=f"d{k}", start=tuple(start), radius=base.radius))
    names = {r.name for r in scene.regions}
    if not monitored:
        formula = "true"
    elif {"R", "G"} <= names and len(names) == 2:  # hide from R, see G: each drone
        formula = " & ".join(f"G !visible({r.name},R) & F visible({r.name},G)" for r in robots)
    else:
        terms = [
            "(" + " | ".join(f"visible({d.name},{g.name})" for d in robots) + ")"
            for g in scene.regions
        ]
        formula = "F (" + " & ".join(terms) + ")"
    spec = dataclasses.replace(scene.spec, formula=formula)
    return dataclasses.replace(scene, robots=tuple(robots), spec=spec)


def measure_env(scene: Scene, steps: int, *, dynamics: str = "pybullet") -> tuple[float, float]:
    """(control steps per CPU second, per wall second) over ``steps`` steps after 10 (the
    actions are drawn before: only ``env.step`` is timed).
    """
    env = envs.parallel_env(scene, max_steps=steps + 20, dynamics=dynamics)
    env.reset(seed=0)
    rng = np.random.default_rng(0)
    team = env.possible_agents
    draws = (0.3 * rng.standard_normal((steps + 10, len(team), 3))).astype(np.float32)
    actions = [dict(zip(team, row)) for row in draws]
    at = 0

    def run(n: int) -> int:
        nonlocal at
        done = 0
        for _ in range(n):
            if not env.agents:
                break
            act = actions[at]
            if len(env.agents) < len(team):  # a drone crashed: the live ones' actions
                act = {a: act[a] for a in env.agents}
            env.step(act)
            at += 1
            done += 1
        return done

    run(10)
    c0, t0 = time.process_time(), time.perf_counter()
    done = run(steps)
    cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    env.close()
    return done / max(cpu, 1e-9), done / max(wall, 1e-9)


def measure_raw(
    scene: Scene, n: int, steps: int, *, flying: bool = False
) -> tuple[float, float]:
    """(physics steps per CPU second, per wall second) of bare ``stepSimulation`` with n
    drone bodies in the scene's world (gravity off, so nothing falls or collides); with
    ``flying``, under gravity with every drone's hover rotor forces and yaw torque applied
    before each step (the env's PyBullet calls without its Python control or monitor).
    """
    client = connect(gui=False)
    try:
        p.setTimeStep(1.0 / PHYSICS_HZ, physicsClientId=client)
        if flying:
            p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=client)
        build_bodies(client, World(scene).solids, visual=False)
        drones = []
        for r in team_scene(scene, n, monitored=False).robots:
            start = list(r.start) + [0.5] * (3 - len(r.start))
            drones.append(Quadrotor(client, start))
        set_team_rpm(drones, np.full((len(drones), 4), HOVER_RPM))
        calls = [c for d in drones for c in d.force_calls()] if flying else []

        def physics_step() -> None:
            for call in calls:
                call()
            p.stepSimulation(physicsClientId=client)

        for _ in range(10):
            physics_step()
        c0, t0 = time.process_time(), time.perf_counter()
        for _ in range(steps):
            physics_step()
        cpu, wall = time.process_time() - c0, time.perf_counter() - t0
    finally:
        p.disconnect(physicsClientId=client)
    return steps / max(cpu, 1e-9), steps / max(wall, 1e-9)


def measure_vector(scene: Scene, n: int, steps: int, *, form: str = "gymnasium") -> float:
    """Env steps (copies x control steps) per wall second of ``envs.vector_env(n, scene)``
    (``form="pettingzoo"``: ``envs.pettingzoo_vector_env``, one row per agent and copy), one
    process per copy, every atom monitored, over ``steps`` steps after 10.
    """
    make = envs.vector_env if form == "gymnasium" else envs.pettingzoo_vector_env
    vec = make(n, scene, max_steps=steps + 20)
    try:
        vec.reset(seed=0)
        rng = np.random.default_rng(0)
        shape = vec.action_space.shape if form == "gymnasium" else (vec.num_envs, 3)

        def run(k: int) -> None:
            for _ in range(k):
                vec.step((0.3 * rng.standard_normal(shape)).astype(np.float32))

        run(10)
        t0 = time.perf_counter()
        run(steps)
        wall = time.perf_counter() - t0
    finally:
        vec.close()
    return n * steps / max(wall, 1e-9)


def _cell(cpu: float, wall: float, hz: float) -> str:
    return f"{cpu:.0f} ({wall:.0f}) | {cpu / hz:.1f} ({wall / hz:.1f})"


def run(ns: Any) -> int:
    """Print the table (Markdown) for ``ns.scenes`` (default the paper's two)."""
    steps = int(getattr(ns, "env_steps", 240))
    if steps <= 0:
        raise InputError(
            f"must be a positive number of control steps, got {steps}", field="--env-steps"
        )
    paths = ns.scenes or [str(REPO / s) for s in SCENES]
    load = os.getloadavg()
    print(
        f"# env throughput: {steps} control steps at {CONTROL_HZ} Hz ({PHYSICS_HZ} Hz physics),"
        f" load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}, {os.cpu_count()} CPUs"
    )
    print("# each pair: steps/s CPU (wall) | x real time CPU (wall)")
    print(
        "| scene | drones | atoms | PyBullet, monitored | | PyBullet, no monitor | "
        "| kinematic, monitored | | kinematic, no monitor | | raw PyBullet | "
        "| raw PyBullet, hovering | | monitored / raw |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for path in paths:
        scene = load_scene(path)
        for n in getattr(ns, "drones", None) or TEAMS:
            team, bare = team_scene(scene, n), team_scene(scene, n, monitored=False)
            probe = envs.parallel_env(team, dynamics="kinematic")
            atoms = len(probe.atom_monitor.atoms)
            probe.close()
            rates = [
                measure_env(s, steps, dynamics=d) for d in ("pybullet", "kinematic")
                for s in (team, bare)
            ]
            raw = measure_raw(scene, n, steps * PHYSICS_HZ // CONTROL_HZ)
            hover = measure_raw(scene, n, steps * PHYSICS_HZ // CONTROL_HZ, flying=True)
            cells = [_cell(*r, CONTROL_HZ) for r in rates]
            cells += [_cell(*raw, PHYSICS_HZ), _cell(*hover, PHYSICS_HZ)]
            share = (rates[0][0] / CONTROL_HZ) / (raw[0] / PHYSICS_HZ)  # CPU time, x real time
            print(
                f"| {scene.name} | {n} | {atoms} | " + " | ".join(cells) + f" | {100 * share:.1f} % |",
                flush=True,
            )
    print(
        "\n# vectorised, one process per copy, the scene's own team: envs.vector_env(N)"
        " (Gymnasium, AsyncVectorEnv), envs.pettingzoo_vector_env(N) (PettingZoo, SuperSuit)"
    )
    print("| scene | form | N | env steps/s wall | x real time (all copies) |")
    print("|---|---|---|---|---|")
    for path in paths:
        scene = load_scene(path)
        for form in ("gymnasium", "pettingzoo"):
            for copies in (1, 2):
                try:
                    rate = measure_vector(scene, copies, steps, form=form)
                except InputError as exc:  # e.g. SuperSuit missing
                    print(f"| {scene.name} | {form} | {copies} | - ({exc.what}) | - |")
                    continue
                print(
                    f"| {scene.name} | {form} | {copies} | {rate:.0f} | {rate / CONTROL_HZ:.1f} |",
                    flush=True,
                )
    return 0
