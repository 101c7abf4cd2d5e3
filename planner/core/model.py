"""Scene model: frozen dataclasses for a scene and everything in it (format version 1).

The loader that builds them from TOML and validates every field is :mod:`planner.scene`;
the format is documented field by field in ``scenes/README.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from planner.core.geometry import Box

FORMAT_VERSION = 1
METHODS = ("fast", "paper")
ENCODINGS = ("linear", "paper")
EXECUTORS = ("local", "ray")  # labelling engines: the local process pool, Ray tasks
HORIZON_CAP = 128  # plan steps tried at most when the scene gives no spec.horizon


@dataclass(frozen=True, slots=True, kw_only=True)
class Robot:
    """A drone: its name, start position (scene dims) and collision radius."""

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
    """The ``[planner]`` table: visibility method, encoding, depths, budget, workers, executor."""

    method: str = "fast"  # "fast" | "paper"
    encoding: str = "linear"  # "linear" | "paper"
    max_depth: int = 7  # octree depth limit
    base_depth: int = 0  # uniform depth of the initial lattice (<= max_depth); 0 = the root
    fixed_horizon: bool = False  # plans of exactly spec.horizon steps (the paper's N)
    time_limit_s: float = 600.0
    workers: int = 0  # 0 = one per core
    executor: str = "local"  # "local" (process pool) | "ray" (Ray tasks; docs/scaling.md)
    ray_address: str = ""  # executor "ray": the cluster to join; "" = start a local Ray


@dataclass(frozen=True, slots=True, kw_only=True)
class BoxObstacle:
    """An axis-aligned box (2D or 3D, scene dims)."""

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
    """A triangle mesh read from a file, scaled then translated.

    ``closed`` (the default): a watertight mesh, the solid it encloses. ``closed=False``: open
    opaque surfaces, the triangles themselves (no inside); need not be watertight.
    """

    kind: ClassVar[str] = "mesh"
    index: int
    file: str  # as written (relative to the scene file)
    translate: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale: float = 1.0
    vertices: np.ndarray = field(repr=False)  # (n, 3) float64, scaled then translated
    faces: np.ndarray = field(repr=False)  # (m, 3) int64 (closed: outward-oriented)
    closed: bool = True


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
    """A validated scene: world, spec, planner options, robots, regions and obstacles."""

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

    def with_box(self, box: Box) -> Scene:
        """This scene with one more solid box obstacle (index: the next one), as inserted at
        run time (``parkrangers run --add-obstacle``).
        """
        extra = BoxObstacle(index=len(self.obstacles), box=box)
        return dataclasses.replace(self, obstacles=(*self.obstacles, extra))

    def obstacle_counts(self) -> dict[str, int]:
        """Number of obstacles per type, in order of first appearance."""
        counts: dict[str, int] = {}
        for ob in self.obstacles:
            counts[ob.kind] = counts.get(ob.kind, 0) + 1
        return counts
