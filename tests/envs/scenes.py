"""Scenes for the environment tests (imported by them; not a test module): a small walled
world built from the scene dataclasses, and the shipped scenes when present."""

from __future__ import annotations

from pathlib import Path

import pytest

from planner.core.geometry import Box
from planner.scene import BoxObstacle, PlannerOptions, Region, Robot, Scene, Spec
from tests.paths import REPO

REAL_SCENES = ("wildlife_count.toml", "industrial_survey.toml")


def wall_scene(
    formula: str = "G !visible(x,R) & F visible(x,G) & G !visible(x,y)",
    *,
    robots: tuple[tuple[str, tuple[float, float, float]], ...] = (
        ("x", (3.0, 3.0, 3.0)),
        ("y", (13.0, 10.0, 3.0)),
    ),
    wall_top: float = 8.0,
) -> Scene:
    """20 x 20 x 10 m world split by a wall (x in [8, 10], full width, ``wall_top`` m high).

    Region G (west, x in [2, 6]) and region R (east, x in [14, 18]) sit on the ground; the
    drone x starts west, y east, so x fully sees G and is fully hidden from R and from y.
    """
    return Scene(
        path="",
        name="wall",
        description="test scene",
        dimensions=3,
        bounds=Box.of((0, 0, 0), (20, 20, 10)),
        spec=Spec(formula=formula, horizon=10),
        planner=PlannerOptions(),
        robots=tuple(Robot(name=n, start=s, radius=0.2) for n, s in robots),
        regions=(
            Region(name="R", box=Box.of((14, 2, 0), (18, 6, 2))),
            Region(name="G", box=Box.of((2, 14, 0), (6, 18, 2))),
        ),
        obstacles=(BoxObstacle(index=0, box=Box.of((8, 0, 0), (10, 20, wall_top))),),
    )


def real_scene(name: str) -> Path:
    path = REPO / "scenes" / name
    if not path.is_file():
        pytest.skip(f"scenes/{name} is not in the checkout yet")
    return path
