"""``parkrangers validate SCENE [--json] [--plot PNG]``: load and check a scene, print a summary.

The summary is ``key: value`` lines, or with ``--json`` one JSON object (:func:`summary_json`);
``--plot`` writes a preview picture of the scene (checked before loading finishes its work).
"""

from __future__ import annotations

import argparse
import json

from execution.cliutil import info
from execution.preview import check_png, save_scene_plot
from planner.scene import Scene, load_scene
from planner.world.shapes import build_solids


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:g}"


def _vec(p) -> str:
    return "[" + ", ".join(_num(v) for v in p) + "]"


def triangle_count(scene: Scene) -> int:
    """Triangles of all obstacle surfaces (``planner.world.shapes``)."""
    return sum(len(s.faces) for s in build_solids(scene))


def summary(scene: Scene) -> list[str]:
    """The lines ``validate`` prints: ``key: value`` pairs, items indented below."""
    b = scene.bounds
    lines = [f"scene: {scene.name}"]
    if scene.description:
        lines.append(f"description: {scene.description}")
    lines += [
        f"file: {scene.path}",
        f"dimensions: {scene.dimensions}",
        f"bounds: {_vec(b.lo)} .. {_vec(b.hi)}",
        f"robots: {len(scene.robots)}",
    ]
    lines += [f"  {r.name}: start {_vec(r.start)}, radius {_num(r.radius)}" for r in scene.robots]
    lines.append(f"regions: {len(scene.regions)}")
    lines += [f"  {g.name}: {_vec(g.box.lo)} .. {_vec(g.box.hi)}" for g in scene.regions]
    counts = scene.obstacle_counts()
    by_type = ", ".join(f"{k} {n}" for k, n in counts.items())
    lines.append(f"obstacles: {len(scene.obstacles)}" + (f" ({by_type})" if by_type else ""))
    tris = triangle_count(scene)
    lines.append(f"triangles: {tris if tris is not None else 'unknown (planner.world.shapes missing)'}")
    p = scene.planner
    lines += [
        f"formula: {scene.spec.formula}",
        f"horizon: {scene.spec.horizon if scene.spec.horizon else f'grows (at most {scene.spec.horizon_bound})'}"
        + (" (fixed)" if p.fixed_horizon else ""),
        f"planner: method {p.method}, encoding {p.encoding}, base_depth {p.base_depth}, "
        f"max_depth {p.max_depth}, time_limit_s {_num(p.time_limit_s)}, workers {p.workers}",
    ]
    return lines


def summary_json(scene: Scene) -> dict:
    """The summary as a JSON object (``validate --json``): the same facts as :func:`summary`."""
    p = scene.planner
    return {
        "valid": True,
        "scene": scene.name,
        "file": str(scene.path),
        "dimensions": scene.dimensions,
        "bounds": [list(scene.bounds.lo), list(scene.bounds.hi)],
        "robots": [{"name": r.name, "start": list(r.start), "radius": r.radius} for r in scene.robots],
        "regions": [
            {"name": g.name, "min": list(g.box.lo), "max": list(g.box.hi)} for g in scene.regions
        ],
        "obstacles": dict(scene.obstacle_counts()),
        "triangles": triangle_count(scene),
        "formula": scene.spec.formula,
        "horizon": scene.spec.horizon,
        "horizon_bound": scene.spec.horizon_bound,
        "planner": {
            "method": p.method,
            "encoding": p.encoding,
            "base_depth": p.base_depth,
            "max_depth": p.max_depth,
            "time_limit_s": p.time_limit_s,
            "workers": p.workers,
        },
    }


def run(ns: argparse.Namespace) -> int:
    """Load ``ns.scene`` (raises SceneError / SpecSyntaxError on bad input), print, return 0."""
    plot = getattr(ns, "plot", None)
    if plot:
        check_png(plot, field="--plot")
    scene = load_scene(ns.scene)
    if getattr(ns, "json", False):
        print(json.dumps(summary_json(scene), indent=2))
    else:
        print("\n".join(summary(scene)))
    if plot:
        save_scene_plot(plot, scene)
        info(f"picture: {plot}")
    return 0
