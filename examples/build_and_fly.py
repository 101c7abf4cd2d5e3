"""Build a scene in code, plan a mission over it and fly the plan in the simulator.

Run from anywhere (no arguments needed)::

    python examples/build_and_fly.py [--plot run.png]

The scene is a Python dict with the layout of a scene file (docs: scenes/README.md), checked
and turned into a ``Scene`` by ``planner.scene.scene_from_dict`` exactly as ``load_scene``
checks a TOML file. A drone must see the whole nest area N over a hedge, without ever being
seen from the hide H on the hedge's other side, and then land in the pad P.
"""

from __future__ import annotations

import argparse
import sys

from execution.plot import plot_run, save_plot
from execution.rollout import rollout
from planner.scene import scene_from_dict
from planner.solve import solve_scene
from planner.validate import validate_plan

SCENE = {
    "version": 1,
    "name": "nest-watch",
    "description": "see the nest N over a hedge, unseen from the hide H, then land on the pad P",
    "world": {"dimensions": 2, "bounds": [[0, 0], [16, 12]]},
    "spec": {
        "formula": "G !visible(x, H) & F (visible(x, N) & F in(x, P))",
        "horizon": 10,
    },
    "planner": {"max_depth": 4, "base_depth": 2, "workers": 1, "time_limit_s": 120},
    "robots": [{"name": "x", "start": [1.5, 1.5], "radius": 0.1}],
    "regions": [
        {"name": "H", "min": [12, 1], "max": [15, 3]},  # the hide, east of the hedge
        {"name": "N", "min": [12, 9], "max": [15, 11]},  # the nest, north-east
        {"name": "P", "min": [0.5, 9], "max": [2.5, 11]},  # the landing pad, north-west
    ],
    "obstacles": [{"type": "box", "min": [7.5, -1], "max": [8.5, 8]}],  # the hedge
}


def main(argv: list[str] | None = None) -> int:
    """Plan and fly the scene above; print the plan summary and the run's verdict."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plot", help="also write the run's picture (PNG) here")
    args = ap.parse_args(argv)

    scene = scene_from_dict(SCENE, path="<nest-watch>")
    result = solve_scene(scene)
    plan = result.to_json()
    print(f"plan: {plan['status']}, {len(plan.get('cells', []))} plan steps")
    if plan["status"] != "found":
        return 1
    problems = validate_plan(scene, plan)
    print(f"independent validation: {problems if problems else 'valid'}")
    report = rollout(scene, plan, seed=0).report
    print(
        f"flight: verdict {report['verdict']} after {report['sim_time_s']:.1f} s simulated"
        f" ({len(report['ticks'])} ticks)"
    )
    if args.plot:
        save_plot(args.plot, plot_run(scene, plan, report))
        print(f"picture: {args.plot}")
    return 0 if report["verdict"] == "SATISFIED" else 1


if __name__ == "__main__":
    sys.exit(main())
