"""Scenes in code: :class:`SceneBuilder`, ``scene_to_dict`` and ``save_scene`` (TOML out).

A builder collects a scene document (the dict ``tomllib`` reads from a scene file) and
validates it through the one scene parser (:func:`planner.scene.scene_from_dict`), so a built
scene obeys every rule a file does. ``save_scene`` writes any :class:`Scene` as a format
version 1 file that :func:`planner.scene.load_scene` reads back to an equal scene.

Example:
    >>> from planner.scene.build import SceneBuilder
    >>> b = SceneBuilder("two-boxes", bounds=([0, 0, 0], [20, 20, 10]))
    >>> b.robot("x", start=[2, 2, 5]).region("R", [15, 15, 0], [18, 18, 2])
    SceneBuilder('two-boxes')
    >>> b.box([8, 0, 0], [10, 12, 8]).formula("F visible(x, R)")
    SceneBuilder('two-boxes')
    >>> b.build().regions[0].name
    'R'
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from planner.core.model import (
    BoxObstacle,
    HeightmapObstacle,
    MeshObstacle,
    Obstacle,
    PlannerOptions,
    Scene,
    TurbineObstacle,
)
from planner.scene.generate import to_toml
from planner.scene.load import scene_from_dict
from planner.scene.rasters import GEOTIFF_SUFFIXES, NPY_SUFFIXES

Vec = Sequence[float]


def _vec(v: Vec) -> list[float]:
    return [float(x) for x in v]


class SceneBuilder:
    """Build a scene document step by step; :meth:`build` validates it.

    Args:
        name: scene name (``[a-z0-9-]+``).
        bounds: (min, max) corners of the workspace (2 or 3 coordinates each).
        description: free text.
        base_dir: folder that asset paths (heightmap / mesh ``file``) are relative to.

    Every adder returns the builder (calls chain); values are checked by :meth:`build`.
    """

    def __init__(
        self,
        name: str,
        *,
        bounds: tuple[Vec, Vec],
        description: str = "",
        base_dir: str | Path = ".",
    ) -> None:
        self.base_dir = Path(base_dir)
        self.doc: dict[str, Any] = {"version": 1, "name": name}
        if description:
            self.doc["description"] = description
        lo, hi = bounds
        self.doc["world"] = {"dimensions": len(lo), "bounds": [_vec(lo), _vec(hi)]}
        self.doc["spec"] = {"formula": ""}
        self.doc["robots"], self.doc["regions"], self.doc["obstacles"] = [], [], []

    def __repr__(self) -> str:
        return f"SceneBuilder({self.doc['name']!r})"

    def formula(self, text: str, *, horizon: int | None = None) -> SceneBuilder:
        """Set the LTL formula (and optionally ``spec.horizon``)."""
        self.doc["spec"] = {"formula": text, **({"horizon": horizon} if horizon else {})}
        return self

    def planner(self, **options: Any) -> SceneBuilder:
        """Set ``[planner]`` keys (method, encoding, max_depth, base_depth, time_limit_s, ...)."""
        self.doc["planner"] = dict(options)
        return self

    def robot(self, name: str, start: Vec, *, radius: float = 0.0) -> SceneBuilder:
        self.doc["robots"].append({"name": name, "start": _vec(start), "radius": float(radius)})
        return self

    def region(self, name: str, lo: Vec, hi: Vec) -> SceneBuilder:
        self.doc["regions"].append({"name": name, "min": _vec(lo), "max": _vec(hi)})
        return self

    def box(self, lo: Vec, hi: Vec) -> SceneBuilder:
        self.doc["obstacles"].append({"type": "box", "min": _vec(lo), "max": _vec(hi)})
        return self

    def heightmap(self, **keys: Any) -> SceneBuilder:
        """A heightmap table: ``min``, ``max`` and ``heights`` or ``file`` (see scenes/README)."""
        t: dict[str, Any] = {"type": "heightmap"}
        for k, v in keys.items():
            t[k] = v.tolist() if hasattr(v, "tolist") else v
        self.doc["obstacles"].append(t)
        return self

    def turbine(self, position: Vec, **sizes: float) -> SceneBuilder:
        """A parametric turbine (hub_height, rotor_radius, yaw_deg, ... as keyword sizes)."""
        self.doc["obstacles"].append({"type": "turbine", "position": _vec(position), **sizes})
        return self

    def mesh(self, file: str, **keys: Any) -> SceneBuilder:
        """A mesh obstacle (``translate``, ``scale``, ... as keywords)."""
        self.doc["obstacles"].append({"type": "mesh", "file": file, **keys})
        return self

    def document(self) -> dict[str, Any]:
        """The scene document (empty ``regions`` / ``obstacles`` arrays left out)."""
        return {k: v for k, v in self.doc.items() if v != []}

    def build(self, path: str = "") -> Scene:
        """Validate and return the :class:`Scene` (raises ``SceneError`` like a file would)."""
        return scene_from_dict(self.document(), path=path, base_dir=self.base_dir)

    def save(self, path: str | Path, *, header: str = "") -> Scene:
        """Validate, write the scene to ``path`` (see :func:`save_scene`) and return it."""
        scene = self.build()
        save_scene(scene, path, header=header, base_dir=self.base_dir)
        return scene

    def to_toml(self, *, header: str = "") -> str:
        """The document as TOML text (validated first)."""
        self.build()
        return to_toml(self.document(), header=header)


def _obstacle(obs: Obstacle, rebase: tuple[Path, Path] | None) -> dict[str, Any]:
    if isinstance(obs, BoxObstacle):
        return {"type": "box", "min": list(obs.box.lo), "max": list(obs.box.hi)}
    if isinstance(obs, HeightmapObstacle):
        t: dict[str, Any] = {"type": "heightmap"}
        t["min"], t["max"] = list(obs.footprint.lo), list(obs.footprint.hi)
        if Path(obs.source).suffix.lower() in GEOTIFF_SUFFIXES + NPY_SUFFIXES:
            t["file"] = _asset(obs.source, rebase)
        else:  # inline heights, or a PNG's heights as scaled (exact float64 values)
            t["heights"] = obs.heights.tolist()
        return t
    if isinstance(obs, MeshObstacle):
        t = {"type": "mesh", "file": _asset(obs.file, rebase)}
        t["translate"], t["scale"] = list(obs.translate), obs.scale
        if getattr(obs, "closed", True) is False:
            t["closed"] = False
        return t
    assert isinstance(obs, TurbineObstacle)
    keys = ("hub_height", "rotor_radius", "tower_radius", "blade_width", "blade_thickness")
    t = {"type": "turbine", "position": list(obs.position)}
    t.update({k: getattr(obs, k) for k in (*keys, "yaw_deg", "rotor_deg")})
    return t


def _asset(rel: str, rebase: tuple[Path, Path] | None) -> str:
    """An asset path relative to the new scene's folder (``rebase``: old and new folders)."""
    if rebase is None or Path(rel).is_absolute():
        return rel
    src, out = rebase
    return Path(os.path.relpath(src / rel, out)).as_posix()


def scene_to_dict(
    scene: Scene, *, out_dir: str | Path | None = None, base_dir: str | Path | None = None
) -> dict[str, Any]:
    """The scene document of a :class:`Scene` (what ``tomllib`` would read from its file).

    Args:
        scene: any validated scene.
        out_dir: folder the document will be saved in: asset paths are rewritten from the
            scene's own folder (``Path(scene.path).parent``) to be relative to it. None keeps
            them as written.
        base_dir: folder the scene's asset paths are relative to (default: the scene file's
            folder, or the current directory for a scene built in code).
    """
    rebase = None
    if out_dir is not None:
        src = Path(base_dir) if base_dir is not None else Path(scene.path or "x").parent
        rebase = (src.resolve(), Path(out_dir).resolve())
    p, d = scene.planner, PlannerOptions()
    planner = {
        k: getattr(p, k)
        for k in ("method", "encoding", "max_depth", "base_depth", "fixed_horizon")
        + ("time_limit_s", "workers", "executor", "ray_address")
        if getattr(p, k) != getattr(d, k)
    }
    doc: dict[str, Any] = {"version": 1, "name": scene.name}
    if scene.description:
        doc["description"] = scene.description
    doc["world"] = {
        "dimensions": scene.dimensions,
        "bounds": [list(scene.bounds.lo), list(scene.bounds.hi)],
    }
    doc["spec"] = {"formula": scene.spec.formula}
    if scene.spec.horizon is not None:
        doc["spec"]["horizon"] = scene.spec.horizon
    if planner:
        doc["planner"] = planner
    doc["robots"] = [
        {"name": r.name, "start": list(r.start), "radius": r.radius} for r in scene.robots
    ]
    if scene.regions:
        doc["regions"] = [
            {"name": g.name, "min": list(g.box.lo), "max": list(g.box.hi)} for g in scene.regions
        ]
    if scene.obstacles:
        doc["obstacles"] = [_obstacle(o, rebase) for o in scene.obstacles]
    return doc


def save_scene(
    scene: Scene, path: str | Path, *, header: str = "", base_dir: str | Path | None = None
) -> None:
    """Write ``scene`` as a TOML scene file (atomically: temporary file, then rename).

    ``load_scene(path)`` returns an equal scene (same values; ``path`` is the new file). Asset
    paths are rewritten relative to the new file's folder (from ``base_dir``, as for
    :func:`scene_to_dict`).
    """
    path = Path(path)
    text = to_toml(scene_to_dict(scene, out_dir=path.parent, base_dir=base_dir), header=header)
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
