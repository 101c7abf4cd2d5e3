"""``parkrangers plan`` and ``parkrangers check``.

``plan SCENE [--out PLAN.json] [--method] [--encoding] [--workers] [--executor] [--ray-address]
[--time-limit]``: exit 0 when
a plan is found, 1 when none (infeasible or budget exhausted; the file is still written, with
that status and no cells), 2 on bad input. Without ``--out`` the JSON goes to stdout; with it,
stdout gets the path written. ``--plot PNG`` adds a picture of the scene and the planned cells.
Output paths are checked before planning, and the files are published together at the end.
Progress on stderr (:mod:`execution.progress`): the refinement rounds live on a terminal,
else one line when planning starts and one when it ends.

``check SCENE PLAN.json``: independent validation (planner.validate); prints ``valid`` or
``invalid`` and one reason per line on stdout; exit 0 valid, 1 invalid, 2 bad input (unreadable
JSON or not a ``parkrangers-plan/1`` file).
"""

from __future__ import annotations

import argparse
import json
import sys

from execution.cliutil import OutputSet, check_output, info, read_json
from execution.executors import apply_executor, executor_session
from execution.preview import check_png, save_scene_plot
from execution.progress import Progress
from planner.core.errors import InputError, PlanFileError
from planner.core.model import Scene
from planner.plan import PlanResult
from planner.scene import load_scene
from planner.solve import solve_scene
from planner.validate import validate_plan


def run_plan(ns: argparse.Namespace) -> int:
    """``parkrangers plan``: 0 plan found, 1 no plan (infeasible or budget)."""
    workers = getattr(ns, "workers", None)
    if workers is not None and workers < 0:
        raise InputError(f"must be >= 0, got {workers}", field="--workers")
    limit = getattr(ns, "time_limit", None)
    if limit is not None and not limit > 0:
        raise InputError(f"must be > 0 seconds, got {limit}", field="--time-limit")
    scene = apply_executor(ns, load_scene(ns.scene))
    out = getattr(ns, "out", None)
    plot = getattr(ns, "plot", None)
    if out:
        check_output(out, field="--out")
    if plot:
        check_png(plot, field="--plot")
    n = scene.planner.workers if workers is None else workers
    with executor_session(ns, scene, workers=n), Progress() as prog:
        prog.stage(f"planning {scene.name}")
        result = solve_scene(
            scene,
            method=getattr(ns, "method", None),
            encoding=getattr(ns, "encoding", None),
            workers=workers,
            time_limit_s=limit,
            progress=prog.update,
        )
        prog.done(plan_line(result))
    doc = result.to_json()
    text = json.dumps(doc, indent=2) + "\n"
    with OutputSet() as outs:
        if out:
            outs.write(out, text)
        if plot:
            save_scene_plot(outs.temp(plot), scene, doc if result.found else None)
        outs.commit()
    if out:
        print(out)
    else:
        sys.stdout.write(text)
    if plot:
        info(f"picture: {plot}")
    return 0 if result.found else 1


def plan_line(result: PlanResult) -> str:
    """The final line of the planning stage."""
    s = result.stats
    assert s is not None  # solve_scene always reports its stats
    if result.found:
        return (
            f"plan: found, {result.horizon} steps, {s.nodes_processed} nodes, "
            f"{s.refinements} refinements, {s.total_s:.2f} s"
        )
    return f"plan: {result.status} ({result.reason}), {s.total_s:.2f} s"


def read_plan_file(path: str, scene: Scene | None = None) -> dict:
    """The JSON object of a plan file; PlanFileError (one line) if unreadable or malformed, or
    (with ``scene``) when the plan records another scene's name: bad input, not a bad plan.
    """
    obj = read_json(path)
    PlanResult.from_json(obj, file=path)
    if scene is not None and obj["scene"] != scene.name:
        raise PlanFileError(
            f"the plan is for scene {obj['scene']!r}, not {scene.name!r} ({scene.path or scene.name})",
            file=path,
            field="scene",
        )
    return obj


def run_check(ns: argparse.Namespace) -> int:
    """``parkrangers check``: 0 valid, 1 invalid (the reasons on stdout; ``--json``: one object
    ``{"valid": bool, "scene": name, "plan": path, "reasons": [str]}``).
    """
    scene = load_scene(ns.scene)
    obj = read_plan_file(ns.plan, scene)
    reasons = validate_plan(scene, obj)
    if getattr(ns, "json", False):
        doc = {"valid": not reasons, "scene": scene.name, "plan": ns.plan, "reasons": reasons}
        print(json.dumps(doc, indent=2))
        return 1 if reasons else 0
    if not reasons:
        print("valid")
        return 0
    print("invalid")
    for r in reasons:
        print(f"  {r}")
    return 1
