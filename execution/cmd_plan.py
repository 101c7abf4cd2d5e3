"""``parkrangers plan`` and ``parkrangers check``.

``plan SCENE [--out PLAN.json] [--method] [--encoding] [--workers] [--time-limit]``: exit 0 when
a plan is found, 1 when none (infeasible or budget exhausted; the file is still written, with
that status and no cells), 2 on bad input. Without ``--out`` the JSON goes to stdout. One
progress line per refinement round on stderr.

``check SCENE PLAN.json``: independent validation (planner.validate); prints ``valid`` or
``invalid`` and one reason per line on stdout; exit 0 valid, 1 invalid, 2 bad input (unreadable
JSON or not a ``parkrangers-plan/1`` file).
"""

from __future__ import annotations

import argparse
import json
import sys

from execution.cliutil import info, read_json, write_json
from planner.core.errors import InputError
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
    scene = load_scene(ns.scene)
    result = solve_scene(
        scene,
        method=getattr(ns, "method", None),
        encoding=getattr(ns, "encoding", None),
        workers=workers,
        time_limit_s=limit,
        progress=info,
    )
    doc = result.to_json()
    out = getattr(ns, "out", None)
    if out:
        write_json(out, doc)
    else:
        sys.stdout.write(json.dumps(doc, indent=2) + "\n")
    s = result.stats
    assert s is not None  # solve_scene always reports its stats
    if result.found:
        info(
            f"plan: found, {result.horizon} steps, {s.nodes_processed} nodes, "
            f"{s.refinements} refinements, {s.total_s:.2f} s"
        )
        return 0
    info(f"plan: {result.status} ({result.reason}), {s.total_s:.2f} s")
    return 1


def read_plan_file(path: str) -> dict:
    """The JSON object of a plan file; PlanFileError (one line) if unreadable or malformed."""
    obj = read_json(path)
    PlanResult.from_json(obj, file=path)
    return obj


def run_check(ns: argparse.Namespace) -> int:
    """``parkrangers check``: 0 valid, 1 invalid (the reasons on stderr)."""
    scene = load_scene(ns.scene)
    obj = read_plan_file(ns.plan)
    reasons = validate_plan(scene, obj)
    if not reasons:
        print("valid")
        return 0
    print("invalid")
    for r in reasons:
        print(f"  {r}")
    return 1
