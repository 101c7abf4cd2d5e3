"""Validation of a parsed scene document: every check of format version 1, with field paths.

Used through :func:`planner.scene.load_scene` / :func:`planner.scene.scene_from_dict`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from planner.errors import InputError, SceneError, SpecSyntaxError
from planner.geometry import Box
from planner.scene import (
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
from planner.scene_assets import AssetError, read_mesh, read_png_heights

NAME_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_-]*")
SCENE_NAME_RE = re.compile(r"[a-z0-9-]+")
MAX_DEPTH_LIMIT = 12


def _fmt(v: Any) -> str:
    """A value as the user wrote it (TOML spelling), shortened."""
    if isinstance(v, bool):
        s = "true" if v else "false"
    elif isinstance(v, float):
        s = str(int(v)) if v.is_integer() else repr(v)
    elif isinstance(v, int):
        s = str(v)
    elif isinstance(v, str):
        s = '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    elif isinstance(v, (list, tuple)):
        s = "[" + ", ".join(_fmt(x) for x in v) + "]"
    elif isinstance(v, Mapping):
        s = "{" + ", ".join(f"{k} = {_fmt(x)}" for k, x in v.items()) + "}"
    elif isinstance(v, np.ndarray):
        s = _fmt(v.tolist())
    else:
        s = type(v).__name__
    s = s.replace("\n", " ")
    return s if len(s) <= 80 else s[:77] + "..."


def _type_name(v: Any) -> str:
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "an array"
    if isinstance(v, Mapping):
        return "a table"
    return "a " + type(v).__name__


class Loader:
    """Validation state for one document: the file name, asset folder and dimensions."""

    def __init__(self, file: str, base_dir: Path) -> None:
        self.file = file
        self.base_dir = base_dir
        self.dims = 3

    # -- primitive checks ---------------------------------------------------------------------

    def err(self, what: str, where: str) -> SceneError:
        return SceneError(what, file=self.file, field=where)

    def table(self, v: Any, where: str, *, required: tuple[str, ...], optional: tuple[str, ...]):
        if not isinstance(v, Mapping):
            raise self.err(f"must be a table, got {_type_name(v)} {_fmt(v)}", where)
        allowed = required + optional
        for key in v:
            if key not in allowed:
                sub = f"{where}.{key}" if where else str(key)
                raise self.err(f"unknown key (allowed: {', '.join(allowed)})", sub)
        for key in required:
            if key not in v:
                sub = f"{where}.{key}" if where else key
                raise self.err("missing (required)", sub)
        return v

    def array(self, v: Any, where: str) -> list:
        if not isinstance(v, list):
            raise self.err(f"must be an array, got {_type_name(v)} {_fmt(v)}", where)
        return v

    def string(self, v: Any, where: str) -> str:
        if not isinstance(v, str):
            raise self.err(f"must be a string, got {_type_name(v)} {_fmt(v)}", where)
        return v

    def integer(self, v: Any, where: str, *, lo: int | None = None, hi: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise self.err(f"must be an integer, got {_type_name(v)} {_fmt(v)}", where)
        if lo is not None and v < lo or hi is not None and v > hi:
            rng = (
                f"from {lo} to {hi}"
                if lo is not None and hi is not None
                else (f">= {lo}" if lo is not None else f"<= {hi}")
            )
            raise self.err(f"must be {rng}, got {v}", where)
        return v

    def boolean(self, v: Any, where: str) -> bool:
        if not isinstance(v, bool):
            raise self.err(f"must be true or false, got {_type_name(v)} {_fmt(v)}", where)
        return v

    def number(self, v: Any, where: str, *, positive: bool = False, nonneg: bool = False) -> float:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self.err(f"must be a number, got {_type_name(v)} {_fmt(v)}", where)
        x = float(v)
        if not math.isfinite(x):
            raise self.err(f"must be finite, got {_fmt(v)}", where)
        if positive and x <= 0:
            raise self.err(f"must be > 0, got {_fmt(v)}", where)
        if nonneg and x < 0:
            raise self.err(f"must be >= 0, got {_fmt(v)}", where)
        return x

    def vector(self, v: Any, where: str, n: int) -> tuple[float, ...]:
        arr = self.array(v, where)
        if len(arr) != n:
            what = f"{self.dims}D scene" if n == self.dims else f"{n} coordinates expected"
            raise self.err(f"must have {n} coordinates ({what}), got {_fmt(v)}", where)
        return tuple(self.number(x, f"{where}[{i}]") for i, x in enumerate(arr))

    def box(self, d: Mapping, where: str, n: int, *, keys: tuple[str, str] = (".min", ".max")):
        """Box from ``d["min"]``, ``d["max"]``; fields named ``where + keys[0|1]``."""
        lo = self.vector(d["min"], f"{where}{keys[0]}", n)
        hi = self.vector(d["max"], f"{where}{keys[1]}", n)
        if any(a >= b for a, b in zip(lo, hi)):
            what = f"must exceed min {_fmt(lo)} in every coordinate, got {_fmt(hi)}"
            raise self.err(what, f"{where}{keys[1]}")
        return Box(lo, hi)

    def name(self, v: Any, where: str) -> str:
        s = self.string(v, where)
        if not NAME_RE.fullmatch(s):
            raise self.err(f"must match [A-Za-z_][A-Za-z0-9_-]*, got {_fmt(s)}", where)
        return s

    def choice(self, v: Any, where: str, options: tuple[str, ...]) -> str:
        s = self.string(v, where)
        if s not in options:
            raise self.err(f"must be one of {', '.join(options)}, got {_fmt(s)}", where)
        return s

    def tables(self, data: Mapping, key: str) -> list:
        v = data.get(key, [])
        arr = self.array(v, key)
        for i, t in enumerate(arr):
            if not isinstance(t, Mapping):
                raise self.err(
                    f"must be a table ([[{key}]]), got {_type_name(t)} {_fmt(t)}", f"{key}[{i}]"
                )
        return arr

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
            raise self.err(f"must match [a-z0-9-]+, got {_fmt(name)}", "name")
        description = self.string(data.get("description", ""), "description")
        world = self.table(data["world"], "world", required=("dimensions", "bounds"), optional=())
        self.dims = dims = self.integer(world["dimensions"], "world.dimensions")
        if dims not in (2, 3):
            raise self.err(f"must be 2 or 3, got {dims}", "world.dimensions")
        corners = self.array(world["bounds"], "world.bounds")
        if len(corners) != 2:
            raise self.err(f"must be [min, max], got {_fmt(corners)}", "world.bounds")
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
        for kind, items in (("robots", robots), ("regions", regions)):
            for i, item in enumerate(items):
                if item.name in seen:
                    raise self.err(
                        f"duplicate name {_fmt(item.name)} (already used by "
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
        fields = (
            "method",
            "encoding",
            "max_depth",
            "base_depth",
            "fixed_horizon",
            "time_limit_s",
            "workers",
        )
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
        )

    def robot(self, t: Mapping, where: str, bounds: Box) -> Robot:
        self.table(t, where, required=("name", "start"), optional=("radius",))
        name = self.name(t["name"], f"{where}.name")
        start = self.vector(t["start"], f"{where}.start", self.dims)
        if not bounds.contains_point(start):
            raise self.err(
                f"outside the world bounds {_fmt(bounds.lo)}..{_fmt(bounds.hi)}, got {_fmt(start)}",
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
                f"region {_fmt(box.lo)}..{_fmt(box.hi)} is not inside the world "
                f"bounds {_fmt(bounds.lo)}..{_fmt(bounds.hi)}",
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
                f"only box obstacles are allowed in a 2D scene, got {_fmt(kind)}", f"{where}.type"
            )
        if kind == "box":
            self.table(t, where, required=("type", "min", "max"), optional=())
            return BoxObstacle(index=index, box=self.box(t, where, self.dims))
        if kind == "heightmap":
            return self.heightmap(t, index, where, bounds)
        if kind == "mesh":
            return self.mesh(t, index, where)
        return self.turbine(t, index, where)

    def heightmap(self, t: Mapping, index: int, where: str, bounds: Box) -> HeightmapObstacle:
        self.table(
            t, where, required=("type", "min", "max"), optional=("heights", "file", "height_max")
        )
        footprint = self.box(t, where, 2)
        if ("heights" in t) == ("file" in t):
            raise self.err(
                "give either heights (inline grid) or file (PNG), not "
                + ("both" if "file" in t else "neither"),
                f"{where}.heights",
            )
        source = ""
        if "heights" in t:
            if "height_max" in t:
                raise self.err("only used with file (a PNG heightmap)", f"{where}.height_max")
            heights = self.height_grid(t["heights"], f"{where}.heights")
        else:
            if "height_max" not in t:
                raise self.err("missing (required with file)", f"{where}.height_max")
            hmax = self.number(t["height_max"], f"{where}.height_max", positive=True)
            source = self.string(t["file"], f"{where}.file")
            heights = self.png_heights(source, f"{where}.file") * hmax
        zmin = bounds.lo[2]
        low = float(heights.min())
        if low < zmin:
            raise self.err(
                f"heights must not go below the world's min z {_fmt(zmin)}, got {_fmt(low)}",
                f"{where}.{'heights' if not source else 'file'}",
            )
        heights.setflags(write=False)
        return HeightmapObstacle(index=index, footprint=footprint, heights=heights, source=source)

    def height_grid(self, v: Any, where: str) -> np.ndarray:
        rows = self.array(v, where)
        if len(rows) < 2:
            raise self.err(f"needs at least 2 rows (a 2x2 grid), got {len(rows)}", where)
        out = []
        for j, row in enumerate(rows):
            row = self.array(row, f"{where}[{j}]")
            if len(row) < 2:
                raise self.err(
                    f"needs at least 2 columns (a 2x2 grid), got {len(row)}", f"{where}[{j}]"
                )
            if out and len(row) != len(out[0]):
                raise self.err(
                    f"ragged grid: row {j} has {len(row)} values, row 0 has {len(out[0])}",
                    f"{where}[{j}]",
                )
            out.append([self.number(h, f"{where}[{j}][{i}]") for i, h in enumerate(row)])
        return np.array(out, dtype=np.float64)

    def asset(self, rel: str, where: str) -> Path:
        if not rel:
            raise self.err("must not be empty", where)
        p = self.base_dir / rel
        if not p.is_file():
            raise self.err(f"file not found: {str(p)!r}", where)
        return p

    def png_heights(self, rel: str, where: str) -> np.ndarray:
        """(ny, nx) float64 in [0, 1], row 0 at min y (the image's bottom row)."""
        try:
            return read_png_heights(self.asset(rel, where))
        except AssetError as exc:
            raise self.err(str(exc), where) from None

    def mesh(self, t: Mapping, index: int, where: str) -> MeshObstacle:
        self.table(t, where, required=("type", "file"), optional=("translate", "scale"))
        rel = self.string(t["file"], f"{where}.file")
        translate = self.vector(t.get("translate", [0.0, 0.0, 0.0]), f"{where}.translate", 3)
        scale = self.number(t.get("scale", 1.0), f"{where}.scale", positive=True)
        try:
            vertices, faces = read_mesh(self.asset(rel, f"{where}.file"))
        except AssetError as exc:
            raise self.err(str(exc), f"{where}.file") from None
        vertices = vertices * scale + np.asarray(translate)
        vertices.setflags(write=False)
        faces.setflags(write=False)
        return MeshObstacle(
            index=index,
            file=rel,
            translate=translate,
            scale=scale,  # type: ignore[arg-type]
            vertices=vertices,
            faces=faces,
        )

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
                f"must be below hub_height {_fmt(kw['hub_height'])} (blades would "
                f"reach the base), got {_fmt(kw['rotor_radius'])}",
                f"{where}.rotor_radius",
            )
        if kw["tower_radius"] >= kw["rotor_radius"]:
            raise self.err(
                f"must be below rotor_radius {_fmt(kw['rotor_radius'])}, got "
                f"{_fmt(kw['tower_radius'])}",
                f"{where}.tower_radius",
            )
        position = self.vector(t["position"], f"{where}.position", 3)
        return TurbineObstacle(index=index, position=position, **kw)  # type: ignore[arg-type]

    # -- cross checks -------------------------------------------------------------------------

    def check_formula(self, scene: Scene) -> None:
        """Parse the formula and check its names against the scene's robots and regions."""
        from planner.ltl import check_names, parse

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
        from planner.world import Occupancy, World

        world = World(scene)
        for i, r in enumerate(scene.robots):
            occ = world.box_occupancy(Box.point(r.start), radius=r.radius)
            if occ != Occupancy.FREE:
                raise self.err(
                    f"robot {r.name} at {_fmt(r.start)} with radius "
                    f"{_fmt(r.radius)} touches an obstacle",
                    f"robots[{i}].start",
                )
