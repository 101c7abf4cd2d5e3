"""Scene model (frozen, validated dataclasses) and the TOML loader: the only scene parser.

Format version 1 is documented field by field in ``scenes/README.md``. Every problem with a
scene file raises :class:`planner.errors.SceneError` naming the file, the field path and the
offending value, e.g. ``scenes/x.toml: obstacles[3].max: must exceed min, got [1, 1, 0]``.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from planner.errors import SceneError
from planner.geometry import Box

FORMAT_VERSION = 1
METHODS = ("fast", "paper")
ENCODINGS = ("linear", "paper")
HORIZON_CAP = 128  # plan steps tried at most when the scene gives no spec.horizon


@dataclass(frozen=True, slots=True, kw_only=True)
class Robot:
    name: str
    start: tuple[float, ...]
    radius: float = 0.0  # metres; 0 = point robot


@dataclass(frozen=True, slots=True, kw_only=True)
class Region:
    """A user region: a visibility target, never subdivided."""

    name: str
    box: Box


@dataclass(frozen=True, slots=True, kw_only=True)
class Spec:
    """The requirement: a formula and, optionally, a bound on the plan's length.

    ``horizon`` is the maximum number of plan steps (transitions), >= 1, or None: the planner
    then grows the horizon as refinement needs, up to :data:`HORIZON_CAP` steps.
    """

    formula: str  # as written in the file
    horizon: int | None = None

    @property
    def horizon_bound(self) -> int:
        """The most plan steps the planner tries (``horizon``, or ``HORIZON_CAP``)."""
        return HORIZON_CAP if self.horizon is None else self.horizon


@dataclass(frozen=True, slots=True, kw_only=True)
class PlannerOptions:
    method: str = "fast"  # "fast" | "paper"
    encoding: str = "linear"  # "linear" | "paper"
    max_depth: int = 7  # octree depth limit
    base_depth: int = 0  # uniform depth of the initial lattice (<= max_depth); 0 = the root
    fixed_horizon: bool = False  # plans of exactly spec.horizon steps (the paper's N)
    time_limit_s: float = 600.0
    workers: int = 0  # 0 = one per core


@dataclass(frozen=True, slots=True, kw_only=True)
class BoxObstacle:
    kind: ClassVar[str] = "box"
    index: int
    box: Box


@dataclass(frozen=True, slots=True, kw_only=True)
class HeightmapObstacle:
    """Terrain: solid below a surface sampled on a regular grid over ``footprint`` (x, y)."""

    kind: ClassVar[str] = "heightmap"
    index: int
    footprint: Box  # 2D box (x, y)
    heights: np.ndarray = field(repr=False)  # (ny, nx) float64, row j at y_j, column i at x_i
    source: str = ""  # PNG path or "" for inline heights


@dataclass(frozen=True, slots=True, kw_only=True)
class MeshObstacle:
    kind: ClassVar[str] = "mesh"
    index: int
    file: str  # as written (relative to the scene file)
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: float = 1.0
    vertices: np.ndarray = field(repr=False)  # (n, 3) float64, scaled then translated
    faces: np.ndarray = field(repr=False)  # (m, 3) int64, closed and outward-oriented


@dataclass(frozen=True, slots=True, kw_only=True)
class TurbineObstacle:
    """Parametric wind turbine built from convex pieces (tower, nacelle, hub, three blades)."""

    kind: ClassVar[str] = "turbine"
    index: int
    position: tuple[float, float, float]  # tower base centre (x, y, z)
    hub_height: float = 20.0  # m above the base
    rotor_radius: float = 10.0  # m
    yaw_deg: float = 0.0  # rotor axis direction in the x-y plane, degrees from +x
    rotor_deg: float = 0.0  # rotation of the blades about the rotor axis
    tower_radius: float = 1.0  # m, at the base
    blade_width: float = 1.0  # m (chord)
    blade_thickness: float = 0.4  # m


Obstacle = BoxObstacle | HeightmapObstacle | MeshObstacle | TurbineObstacle


@dataclass(frozen=True, slots=True, kw_only=True)
class Scene:
    path: str  # file it was loaded from ("" when built in code)
    name: str
    description: str
    dimensions: int  # 2 or 3
    bounds: Box
    spec: Spec
    planner: PlannerOptions
    robots: tuple[Robot, ...]
    regions: tuple[Region, ...]
    obstacles: tuple[Obstacle, ...]

    def robot(self, name: str) -> Robot:
        return next(r for r in self.robots if r.name == name)

    def region(self, name: str) -> Region:
        return next(r for r in self.regions if r.name == name)

    def obstacle_counts(self) -> dict[str, int]:
        """Number of obstacles per type, in order of first appearance."""
        counts: dict[str, int] = {}
        for ob in self.obstacles:
            counts[ob.kind] = counts.get(ob.kind, 0) + 1
        return counts


# ---------------------------------------------------------------------------------------------
# Loading


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene file (TOML, format version 1).

    Asset paths (PNG heightmaps, meshes) are relative to the scene file's folder.

    Raises:
        SceneError: one-line message naming the file, the field path and the value.
        SpecSyntaxError: the formula does not parse or names an unknown robot/region
            (``field == "spec.formula"``, with the column).
    """
    file = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise SceneError(f"cannot read the file: {exc.strerror or exc}", file=file) from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise SceneError(f"not UTF-8 text (byte {exc.start})", file=file) from None
    except tomllib.TOMLDecodeError as exc:
        msg = str(exc)
        m = re.search(r"\(at line (\d+), column (\d+)\)", msg)
        where = f"line {m.group(1)}" if m else "end of file" if "end of document" in msg else ""
        what = re.sub(r"\s*\(at [^)]*\)", "", msg)
        what = f"TOML syntax error: {what}" + (f" (column {m.group(2)})" if m else "")
        raise SceneError(what, file=file, field=where) from None
    return scene_from_dict(data, path=file, base_dir=Path(path).parent)


def scene_from_dict(
    data: Mapping[str, Any], *, path: str = "", base_dir: str | Path | None = None
) -> Scene:
    """Validate a parsed scene document (as ``tomllib`` returns it) and build the :class:`Scene`.

    Args:
        data: the document: a mapping of TOML values (str, int, float, bool, list, dict).
        path: file name used in error messages and stored in ``Scene.path``.
        base_dir: folder that asset paths are relative to (default: ``path``'s folder, or the
            current directory when ``path`` is empty).

    Raises:
        SceneError, SpecSyntaxError: as :func:`load_scene`.
    """
    base = Path(base_dir) if base_dir is not None else (Path(path).parent if path else Path("."))
    from planner.scene_load import Loader

    return Loader(path, base).scene(data)
