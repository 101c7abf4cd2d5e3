"""``parkrangers validate SCENE``: load and check a scene, print a summary on stdout."""

from __future__ import annotations

import argparse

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


def run(ns: argparse.Namespace) -> int:
    """Load ``ns.scene`` (raises SceneError / SpecSyntaxError on bad input), print, return 0."""
    scene = load_scene(ns.scene)
    print("\n".join(summary(scene)))
    return 0
