"""Control steps per second of the PettingZoo env with monitoring, for 1, 2, 4 and 8 drones.

Usage: ``.venv/bin/python docs/perf/envs_bench.py [SCENE] [--steps N] [--drones 1 2 4 8]``
(default scene ``scenes/industrial_survey.toml``). The team of n drones monitors the survey
formula "F (every region is fully seen by some drone)": one ``visible(d, G)`` atom per drone
and region (the scene's own robots keep their names; extra drones start on a 2 m ring
around the first robot), so the monitoring load grows with the team. Prints a Markdown table: control steps per wall second
(and per CPU second of this process, less sensitive to a busy machine), and the multiple of
real time at the control rate (48 Hz); the "no monitor" columns fly the same team with the
formula ``true``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

import envs
from planner.scene import Robot, Scene, load_scene
from planner.world import World

REPO = Path(__file__).resolve().parents[2]


def team_scene(scene: Scene, n: int, *, monitored: bool = True) -> Scene:
    world = World(scene)
    base = scene.robots[0]
    robots = list(scene.robots[:n])
    grid = [
        (i, j)
        for r in range(1, 6)
        for i in range(-r, r + 1)
        for j in range(-r, r + 1)
        if max(abs(i), abs(j)) == r
    ]
    taken = [np.asarray(r.start, dtype=float) for r in robots]
    for k, (i, j) in enumerate(grid):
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
    if monitored and scene.regions:
        terms = [
            "(" + " | ".join(f"visible({d.name},{g.name})" for d in robots) + ")"
            for g in scene.regions
        ]
        formula = "F (" + " & ".join(terms) + ")"
    else:
        formula = "true"
    spec = dataclasses.replace(scene.spec, formula=formula)
    return dataclasses.replace(scene, robots=tuple(robots), spec=spec)


def measure(scene: Scene, steps: int, seed: int = 0) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second) over ``steps`` control steps after 10
    warm-up steps; gentle random velocity commands (0.3 m/s std)."""
    env = envs.parallel_env(scene, max_steps=steps + 20)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)

    def run(n: int) -> int:
        done = 0
        for _ in range(n):
            if not env.agents:
                break
            acts = {a: (0.3 * rng.standard_normal(3)).astype(np.float32) for a in env.agents}
            env.step(acts)
            done += 1
        return done

    run(10)
    t0, c0 = time.perf_counter(), time.process_time()
    done = run(steps)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    env.close()
    return done / wall, done / cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene", nargs="?", default=str(REPO / "scenes" / "industrial_survey.toml"))
    ap.add_argument("--steps", type=int, default=480)
    ap.add_argument("--drones", type=int, nargs="+", default=[1, 2, 4, 8])
    ns = ap.parse_args()
    scene = load_scene(ns.scene)
    print(
        f"scene {scene.name}: {len(scene.obstacles)} obstacles, {ns.steps} control steps at 48 Hz"
    )
    print(
        "| drones | atoms | steps/s wall (CPU) | x real time wall (CPU) | no monitor: steps/s wall (CPU) | x real time |"
    )
    print("|---|---|---|---|---|---|")
    for n in ns.drones:
        team = team_scene(scene, n)
        k = len(envs.parallel_env(team).atom_monitor.atoms)
        mw, mc = measure(team, ns.steps)
        rw, rc = measure(team_scene(scene, n, monitored=False), ns.steps)
        print(
            f"| {n} | {k} | {mw:.0f} ({mc:.0f}) | {mw / 48:.1f} ({mc / 48:.1f}) "
            f"| {rw:.0f} ({rc:.0f}) | {rw / 48:.1f} ({rc / 48:.1f}) |"
        )


if __name__ == "__main__":
    main()
