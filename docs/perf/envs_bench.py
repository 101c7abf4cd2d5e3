"""Control steps per second of the PettingZoo env with monitoring, for 1, 2, 4 and 8 drones.

Usage: ``.venv/bin/python docs/perf/envs_bench.py [SCENE] [--steps N] [--drones 1 2 4 8]``
(default scene ``scenes/industrial_survey.toml``). The team of n drones monitors the survey
formula of ``execution.bench_env.team_scene`` (industrial: "F (every region is fully seen by
some drone)", one ``visible(d, G)`` atom per drone and region; wildlife: each drone hides from
R and sees G) (the scene's own robots keep their names; extra drones start on a 2 m ring
around the first robot), so the monitoring load grows with the team. Prints a Markdown table: control steps per wall second
(and per CPU second of this process, less sensitive to a busy machine), and the multiple of
real time at the control rate (48 Hz); the "no monitor" columns fly the same team with the
formula ``true``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import envs
from execution.bench_env import team_scene
from planner.scene import Scene, load_scene

REPO = Path(__file__).resolve().parents[2]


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
