"""Scene files: TOML -> :class:`planner.core.model.Scene`, every check of format version 1.

The only scene parser. Format version 1 is documented field by field in ``scenes/README.md``.
Every problem with a scene file raises :class:`planner.core.errors.SceneError` naming the
file, the field path and the offending value, e.g.
``scenes/x.toml: obstacles[3].max: must exceed min, got [1, 1, 0]``; the cross checks parse the
formula (:mod:`planner.ltl`) and test every start against the obstacles (:mod:`planner.world`).
"""

from __future__ import annotations

import dataclasses
import re
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from planner.core.errors import InputError, SceneError, SpecSyntaxError
from planner.core.files import read_text
from planner.core.geometry import Box
from planner.core.model import (
    ENCODINGS,
    EXECUTORS,
    FORMAT_VERSION,
    HORIZON_CAP,
    METHODS,
    BoxObstacle,
    MeshObstacle,
    Obstacle,
    PlannerOptions,
    Region,
    Robot,
    Scene,
    Spec,
    TurbineObstacle,
)
from planner.ltl import check_names, parse
from planner.scene.fields import toml_repr
from planner.scene.heightmaps import HeightmapFields
from planner.scene.meshes import mesh_obstacle
from planner.world import Occupancy, World

SCENE_NAME_RE = re.compile(r"[a-z0-9-]+")
MAX_DEPTH_LIMIT = 12


def load_scene(path: str | Path) -> Scene:
    """Load and validate a scene file (TOML, format version 1).

    Asset paths (PNG heightmaps, meshes) are relative to the scene file's folder.

    Raises:
        SceneError: one-line message naming the file, the field path and the value.
        SpecSyntaxError: the formula does not parse or names an unknown robot/region
            (``field == "spec.formula"``, with the column).
    """
    file = str(path)
    text = read_text(path, error=SceneError)  # a directory, unreadable, not UTF-8; BOM ok
    try:
        data = tomllib.loads(text)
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
    return Loader(path, base).scene(data)


class Loader(HeightmapFields):
    """Validation state for one document: the file name, asset folder and dimensions."""

    def __init__(self, file: str, base_dir: Path) -> None:
        super().__init__(file)
        self.base_dir = base_dir

    # -- sections -----------------------------------------------------------------------------

    def scene(self, data: Mapping) -> Scene:
        self.table(
            data,
            "",
            required=("version", "name", "world", "spec", "robots"),
            optional=("description", "planner", "regions", "obstacles"),
        )
        version = self.integer(data["version"], "version")
        if version != FORMAT_VERSION:
            raise self.err(f"unsupported format version {version} (this is version 1)", "version")
        name = self.string(data["name"], "name")
        if not SCENE_NAME_RE.fullmatch(name):
            raise self.err(f"must match [a-z0-9-]+, got {toml_repr(name)}", "name")
        description = self.string(data.get("description", ""), "description")
        world = self.table(data["world"], "world", required=("dimensions", "bounds"), optional=())
        self.dims = dims = self.integer(world["dimensions"], "world.dimensions")
        if dims not in (2, 3):
            raise self.err(f"must be 2 or 3, got {dims}", "world.dimensions")
        corners = self.array(world["bounds"], "world.bounds")
        if len(corners) != 2:
            raise self.err(f"must be [min, max], got {toml_repr(corners)}", "world.bounds")
        bounds = self.box(
            {"min": corners[0], "max": corners[1]}, "world.bounds", dims, keys=("[0]", "[1]")
        )
        spec_t = self.table(data["spec"], "spec", required=("formula",), optional=("horizon",))
        formula = self.string(spec_t["formula"], "spec.formula")
        if not formula.strip():
            raise self.err("must not be empty", "spec.formula")
        horizon = spec_t.get("horizon")
        if horizon is not None:
            horizon = self.integer(horizon, "spec.horizon", lo=1, hi=HORIZON_CAP)
        spec = Spec(formula=formula, horizon=horizon)
        planner = self.planner(data.get("planner", {}))
        if planner.fixed_horizon and horizon is None:
            raise self.err("needs spec.horizon (the fixed plan length N)", "planner.fixed_horizon")
        robots = tuple(
            self.robot(t, f"robots[{i}]", bounds) for i, t in enumerate(self.tables(data, "robots"))
        )
        if not robots:
            raise self.err("at least one robot is required", "robots")
        regions = tuple(
            self.region(t, f"regions[{i}]", bounds)
            for i, t in enumerate(self.tables(data, "regions"))
        )
        seen: dict[str, str] = {}
        named: tuple[tuple[str, tuple[Robot | Region, ...]], ...] = (
            ("robots", robots),
            ("regions", regions),
        )
        for kind, items in named:
            for i, item in enumerate(items):
                if item.name in seen:
                    raise self.err(
                        f"duplicate name {toml_repr(item.name)} (already used by "
                        f"{seen[item.name]}; robots and regions share one namespace)",
                        f"{kind}[{i}].name",
                    )
                seen[item.name] = f"{kind}[{i}]"
        obstacles = tuple(
            self.obstacle(t, i, bounds) for i, t in enumerate(self.tables(data, "obstacles"))
        )
        scene = Scene(
            path=self.file,
            name=name,
            description=description,
            dimensions=dims,
            bounds=bounds,
            spec=spec,
            planner=planner,
            robots=robots,
            regions=regions,
            obstacles=obstacles,
        )
        self.check_formula(scene)
        self.check_starts(scene)
        return scene

    def planner(self, v: Any) -> PlannerOptions:
        fields = tuple(f.name for f in dataclasses.fields(PlannerOptions))
        t = self.table(v, "planner", required=(), optional=fields)
        d = PlannerOptions()
        max_depth = self.integer(
            t.get("max_depth", d.max_depth), "planner.max_depth", lo=1, hi=MAX_DEPTH_LIMIT
        )
        base_depth = self.integer(
            t.get("base_depth", min(d.base_depth, max_depth)), "planner.base_depth", lo=0
        )
        if base_depth > max_depth:
            raise self.err(
                f"must not exceed max_depth {max_depth}, got {base_depth}", "planner.base_depth"
            )
        return PlannerOptions(
            method=self.choice(t.get("method", d.method), "planner.method", METHODS),
            encoding=self.choice(t.get("encoding", d.encoding), "planner.encoding", ENCODINGS),
            max_depth=max_depth,
            base_depth=base_depth,
            fixed_horizon=self.boolean(t.get("fixed_horizon", False), "planner.fixed_horizon"),
            time_limit_s=self.number(
                t.get("time_limit_s", d.time_limit_s), "planner.time_limit_s", positive=True
            ),
            workers=self.integer(t.get("workers", d.workers), "planner.workers", lo=0),
            **self.executor(t),
        )

    def executor(self, t: Mapping) -> dict[str, str]:
        """``executor`` and ``ray_address`` of the ``[planner]`` table (an address needs Ray)."""
        executor = self.choice(t.get("executor", "local"), "planner.executor", EXECUTORS)
        address = self.string(t.get("ray_address", ""), "planner.ray_address")
        if address and executor != "ray":
            raise self.err(
                f'needs executor = "ray", got {toml_repr(address)} with executor {executor!r}',
                "planner.ray_address",
            )
        if any(c.isspace() for c in address):
            raise self.err(f"must be host:port, got {toml_repr(address)}", "planner.ray_address")
        return {"executor": executor, "ray_address": address}

    def robot(self, t: Mapping, where: str, bounds: Box) -> Robot:
        self.table(t, where, required=("name", "start"), optional=("radius",))
        name = self.name(t["name"], f"{where}.name")
        start = self.vector(t["start"], f"{where}.start", self.dims)
        if not bounds.contains_point(start):
            raise self.err(
                f"outside the world bounds {toml_repr(bounds.lo)}..{toml_repr(bounds.hi)}, got {toml_repr(start)}",
                f"{where}.start",
            )
        radius = self.number(t.get("radius", 0.0), f"{where}.radius", nonneg=True)
        return Robot(name=name, start=start, radius=radius)

    def region(self, t: Mapping, where: str, bounds: Box) -> Region:
        self.table(t, where, required=("name", "min", "max"), optional=())
        name = self.name(t["name"], f"{where}.name")
        box = self.box(t, where, self.dims)
        if not bounds.contains_box(box):
            raise self.err(
                f"region {toml_repr(box.lo)}..{toml_repr(box.hi)} is not inside the world "
                f"bounds {toml_repr(bounds.lo)}..{toml_repr(bounds.hi)}",
                where,
            )
        return Region(name=name, box=box)

    # -- obstacles ----------------------------------------------------------------------------

    def obstacle(self, t: Mapping, index: int, bounds: Box) -> Obstacle:
        where = f"obstacles[{index}]"
        if "type" not in t:
            raise self.err("missing (required): box, heightmap, mesh or turbine", f"{where}.type")
        kind = self.choice(t["type"], f"{where}.type", ("box", "heightmap", "mesh", "turbine"))
        if self.dims == 2 and kind != "box":
            raise self.err(
                f"only box obstacles are allowed in a 2D scene, got {toml_repr(kind)}", f"{where}.type"
            )
        if kind == "box":
            self.table(t, where, required=("type", "min", "max"), optional=())
            return BoxObstacle(index=index, box=self.box(t, where, self.dims))
        if kind == "heightmap":
            return self.heightmap(t, index, where, bounds=bounds)
        if kind == "mesh":
            return self.mesh(t, index, where)
        return self.turbine(t, index, where)

    def mesh(self, t: Mapping, index: int, where: str) -> MeshObstacle:
        return mesh_obstacle(self, t, index=index, where=where)

    def turbine(self, t: Mapping, index: int, where: str) -> TurbineObstacle:
        sizes = ("hub_height", "rotor_radius", "tower_radius", "blade_width", "blade_thickness")
        self.table(
            t, where, required=("type", "position"), optional=(*sizes, "yaw_deg", "rotor_deg")
        )
        d = TurbineObstacle(index=index, position=(0.0, 0.0, 0.0))
        kw: dict[str, Any] = {
            k: self.number(t.get(k, getattr(d, k)), f"{where}.{k}", positive=True) for k in sizes
        }
        for k in ("yaw_deg", "rotor_deg"):
            kw[k] = self.number(t.get(k, getattr(d, k)), f"{where}.{k}")
        if kw["rotor_radius"] >= kw["hub_height"]:
            raise self.err(
                f"must be below hub_height {toml_repr(kw['hub_height'])} (blades would "
                f"reach the base), got {toml_repr(kw['rotor_radius'])}",
                f"{where}.rotor_radius",
            )
        if kw["tower_radius"] >= kw["rotor_radius"]:
            raise self.err(
                f"must be below rotor_radius {toml_repr(kw['rotor_radius'])}, got "
                f"{toml_repr(kw['tower_radius'])}",
                f"{where}.tower_radius",
            )
        position = self.vector(t["position"], f"{where}.position", 3)
        return TurbineObstacle(index=index, position=position, **kw)  # type: ignore[arg-type]

    # -- cross checks -------------------------------------------------------------------------

    def check_formula(self, scene: Scene) -> None:
        """Parse the formula and check its names against the scene's robots and regions."""
        text = scene.spec.formula
        robots = [r.name for r in scene.robots]
        regions = [r.name for r in scene.regions]
        try:
            check_names(parse(text), robots, regions, text=text)
        except SpecSyntaxError as exc:
            raise SpecSyntaxError(
                exc.what,
                formula=exc.formula or text,
                column=exc.column,
                file=self.file,
                field="spec.formula",
            ) from None
        except InputError as exc:
            raise SpecSyntaxError(
                exc.what, formula=text, column=0, file=self.file, field="spec.formula"
            ) from None

    def check_starts(self, scene: Scene) -> None:
        """Every robot's start, grown by its radius, must miss every obstacle."""
        if not scene.obstacles:
            return
        world = World(scene)
        for i, r in enumerate(scene.robots):
            occ = world.box_occupancy(Box.point(r.start), radius=r.radius)
            if occ != Occupancy.FREE:
                raise self.err(
                    f"robot {r.name} at {toml_repr(r.start)} with radius "
                    f"{toml_repr(r.radius)} touches an obstacle",
                    f"robots[{i}].start",
                )
