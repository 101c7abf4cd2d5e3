"""Scene stage: TOML scene files -> the validated :class:`Scene` model (format version 1).

``load_scene(path)`` and ``scene_from_dict(data)`` (:mod:`planner.scene.load`) are the only
scene parsers; the model's dataclasses (:mod:`planner.core.model`) are re-exported here, so
``from planner.scene import Scene, load_scene`` is the whole public surface. Asset readers
live in :mod:`planner.scene.assets`, seeded scene generators in :mod:`planner.scene.generate`.
"""

from planner.core.model import (
    ENCODINGS,
    FORMAT_VERSION,
    HORIZON_CAP,
    METHODS,
    BoxObstacle,
    HeightmapObstacle,
    MeshObstacle,
    Obstacle,
    PlannerOptions,
    Region,
    Robot,
    Scene,
    Spec,
    TurbineObstacle,
)
from planner.scene.load import load_scene, scene_from_dict

__all__ = [
    "ENCODINGS",
    "FORMAT_VERSION",
    "HORIZON_CAP",
    "METHODS",
    "BoxObstacle",
    "HeightmapObstacle",
    "MeshObstacle",
    "Obstacle",
    "PlannerOptions",
    "Region",
    "Robot",
    "Scene",
    "Spec",
    "TurbineObstacle",
    "load_scene",
    "scene_from_dict",
]
