"""Replanning latency on the paper scenes, and what reusing the lattice and labels saves.

For each scene: plan, then fly in closed loop (point-mass dynamics: the planner's work does not
depend on them) with a box inserted over the first drone's next planned cell just after it
entered its first plan step; every replan's planning time, labels reused and computed are
read from the run report. Then the same problem (the scene with the box, the drones'
positions at the replan, the remaining formula) is planned from scratch, and the two are
compared: label tests and wall time. ``docs/performance.md`` ("Replanning") quotes the output.

    .venv/bin/python docs/perf/replan_bench.py [--workers 1] [SCENE ...]
"""

from __future__ import annotations

import argparse
import time

from execution.closed_loop import Executor
from execution.rollout import FlightOptions
from execution.trajectory import build_trajectory, parse_cells
from planner.ltl import parse
from planner.replan import Replanner
from planner.scene import load_scene
from planner.solve import solve_scene

SCENES = ("scenes/wildlife_count.toml", "scenes/industrial_survey.toml")


def measure(path: str, *, workers: int) -> None:
    scene = load_scene(path)
    rp = Replanner(scene, workers=workers)
    first = rp.plan()
    plan = first.result.to_json()
    robot = scene.robots[0].name
    robots, cells = parse_cells(plan, scene.dimensions)
    starts = {r.name: r.start for r in scene.robots}
    traj = build_trajectory(plan, starts, cruise=2.0, accel=1.5)
    moves = [k for k in range(len(cells) - 1) if cells[k][robot] != cells[k + 1][robot]]
    k = moves[1] if len(moves) > 1 else moves[0]  # the robot's second move (or its only one)
    tick = max(1, int((traj.step_times[k] + 0.25) * 48))
    box = cells[k + 1][robot]
    print(f"{scene.name}: first plan {first.planning_s:.2f} s, {len(cells) - 1} steps, "
          f"{first.labels_computed} labels; box {box.to_json()} at tick {tick}")
    ex = Executor(scene, plan, options=FlightOptions(dynamics="kinematic"), replanner=rp)
    ex.add_obstacle(box, tick=tick)
    rep = ex.run().report
    for e in rep["replans"]:
        print(f"  replan at tick {e['tick']} ({e['trigger']}): {e['status']}, "
              f"{e.get('steps')} steps, {e.get('rounds')} rounds, planning "
              f"{e.get('planning_s', 0):.2f} s (SMT {e.get('smt_s', 0):.2f} s) + validation "
              f"{e.get('validation_s', 0):.2f} s; labels {e.get('labels_reused')} reused, "
              f"{e.get('labels_recomputed')} computed ({e.get('label_tests')} tests), "
              f"{e['labels_invalidated']} invalidated, {e['cells_invalidated']} cell answers dropped")
        if e.get("status") != "found":
            continue
        again = rp.problem_scene(formula=parse(e["formula"]), starts=e["starts"])
        t0 = time.perf_counter()
        fresh = solve_scene(again, workers=workers)
        wall = time.perf_counter() - t0
        tests = fresh.stats.label_tests
        print(f"  from scratch: {fresh.status}, {len(fresh.cells) - 1 if fresh.found else None} "
              f"steps, {fresh.stats.rounds} rounds, {wall:.2f} s (SMT {fresh.stats.planning_s:.2f}"
              f" s), {fresh.stats.labels_computed} labels ({tests} tests); "
              f"reuse saves {1 - e['label_tests'] / max(tests, 1):.0%} of the label tests and "
              f"{1 - e['planning_s'] / max(wall, 1e-9):.0%} of the wall time")
    print(f"  verdict {rep['verdict']} ({rep['stop_reason']})")
    rp.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenes", nargs="*", default=list(SCENES))
    ap.add_argument("--workers", type=int, default=1, help="labelling processes (0: one per core)")
    ns = ap.parse_args(argv)
    for path in ns.scenes:
        measure(path, workers=ns.workers)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
