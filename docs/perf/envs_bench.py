"""Control steps per second of the PettingZoo env with monitoring, for 1, 2, 4 and 8 drones.

Usage: ``.venv/bin/python docs/perf/envs_bench.py [SCENE] [--steps N] [--drones 1 2 4 8]``
(default scene ``scenes/industrial_survey.toml``). The team of n drones monitors the survey
formula of ``execution.bench_env.team_scene`` (industrial: "F (every region is fully seen by
some drone)", one ``visible(d, G)`` atom per drone and region; wildlife: each drone hides from
R and sees G) (the scene's own robots keep their names; extra drones start on a 2 m ring
around the first robot), so the monitoring load grows with the team. Prints a Markdown table: control steps per wall second
(and per CPU second of this process, less sensitive to a busy machine), and the multiple of
real time at the control rate (48 Hz); the "no monitor" columns fly the same team with the
formula ``true``. Timing: :func:`execution.bench_env.measure_env` (10 warm-up steps; the
actions, gentle random velocity commands of 0.3 m/s std, are drawn before the timed steps).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import envs
from execution.bench_env import measure_env, team_scene
from planner.scene import load_scene

REPO = Path(__file__).resolve().parents[2]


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
        mc, mw = measure_env(team, ns.steps)  # the timing of `parkrangers bench --env`
        rc, rw = measure_env(team_scene(scene, n, monitored=False), ns.steps)
        print(
            f"| {n} | {k} | {mw:.0f} ({mc:.0f}) | {mw / 48:.1f} ({mc / 48:.1f}) "
            f"| {rw:.0f} ({rc:.0f}) | {rw / 48:.1f} ({rc / 48:.1f}) |"
        )


if __name__ == "__main__":
    main()
