"""The ``type = "mesh"`` obstacle table: file, translate, scale, closed.

``closed = true`` (the default): a watertight mesh, the solid it encloses. ``closed = false``:
open opaque surfaces (photogrammetry or game-level meshes), any non-empty set of triangles.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np

from planner.core.model import MeshObstacle
from planner.scene.assets import AssetError, read_mesh
from planner.scene.fields import FieldReader


def mesh_obstacle(reader: FieldReader, t: Mapping, *, index: int, where: str) -> MeshObstacle:
    """Parse one mesh obstacle table (``reader.asset`` resolves the file).

    Raises:
        SceneError: through ``reader.err``, naming ``where`` and the field.
    """
    reader.table(t, where, required=("type", "file"), optional=("translate", "scale", "closed"))
    rel = reader.string(t["file"], f"{where}.file")
    tx, ty, tz = reader.vector(t.get("translate", [0.0, 0.0, 0.0]), f"{where}.translate", 3)
    translate = (tx, ty, tz)
    scale = reader.number(t.get("scale", 1.0), f"{where}.scale", positive=True)
    closed = reader.boolean(t.get("closed", True), f"{where}.closed")
    path: Path = reader.asset(rel, f"{where}.file")  # type: ignore[attr-defined]
    try:
        vertices, faces = read_mesh(path, closed=closed)
    except AssetError as exc:
        raise reader.err(str(exc), f"{where}.file") from None
    vertices = vertices * scale + np.asarray(translate)
    vertices.setflags(write=False)
    faces.setflags(write=False)
    return MeshObstacle(
        index=index,
        file=rel,
        translate=translate,
        scale=scale,
        vertices=vertices,
        faces=faces,
        closed=closed,
    )
