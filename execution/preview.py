"""Scene preview pictures (``validate --plot``, ``plan --plot``): the run picture, unflown."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from execution.cliutil import check_output
from planner.core.errors import InputError
from planner.core.model import Scene


def check_png(path: str | Path, *, field: str) -> Path:
    """``check_output`` for a picture: the name must end in ``.png``."""
    if Path(path).suffix.lower() != ".png":
        raise InputError(f"must end in .png, got {str(path)!r}", file=str(path), field=field)
    return check_output(path, field=field)


def save_scene_plot(path: str | Path, scene: Scene, plan: Mapping | None = None) -> None:
    """Write the top-down (and, in 3D, side) picture of ``scene`` and the plan's cells."""
    from execution.analysis import region_roles  # matplotlib: only when a picture is asked for
    from execution.plot import plot_run, save_plot
    from planner.ltl import parse
    from planner.world.shapes import build_solids

    roles = region_roles(parse(scene.spec.formula), [r.name for r in scene.regions])
    title = f"{scene.name}: " + (f"plan, {len(plan['cells']) - 1} steps" if plan else "scene")
    starts = {"trajectory": {r.name: [list(r.start)] for r in scene.robots}}
    fig = plot_run(scene, plan, starts, roles=roles, solids=build_solids(scene), title=title)
    save_plot(path, fig)
