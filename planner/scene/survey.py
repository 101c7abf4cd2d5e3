"""A survey scene from real data: a DEM (GeoTIFF or ``.npy``) and a CSV list of turbines.

:func:`survey_document` returns the scene document (``parkrangers survey`` writes it as TOML):
the DEM as the terrain (``file`` key), one parametric turbine per CSV row standing on the
terrain, five user regions around each turbine, the paper's eq. 10 formula (at one step every
region is fully seen by some drone) and the drones' starts above everything. The turbine
geometry and the formula are those of the seeded wind farm (:mod:`planner.scene.generate`).

CSV columns (a header row, comma separated, metres and degrees): ``x``, ``y`` (scene metres,
the DEM's own coordinates when its footprint comes from its transform), ``hub_height``,
``rotor_radius``, ``yaw_deg`` (rotor axis, degrees from +x; ``yaw`` is accepted too), and
optionally ``tower_radius`` (default 1.2), ``rotor_deg`` (0). The base z is the lowest terrain
height under the tower, 0.5 m sunk.

Regions per turbine ``tNN`` (3 m cubes, axis ``u``, side ``v``, hub point ``H``, tower radius
``tr``): ``tNN_front`` on the axis ``3.5 tr + 3.7`` m in front of ``H`` (before the rotor),
``tNN_back`` ``tr + 3.5`` m behind, ``tNN_left`` / ``tNN_right`` ``tr + 3.5`` m to either side
of the nacelle centre ``H + tr u``, and ``tNN_base`` in front of the tower foot, 0.5 m above
the highest terrain under it.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planner.core.errors import SceneError
from planner.core.geometry import Box
from planner.core.model import HeightmapObstacle
from planner.scene.assets import AssetError
from planner.scene.generate import (
    DRONE_NAMES,
    DRONE_SPOTS,
    region_box,
    survey_depth,
    survey_formula,
)
from planner.scene.rasters import read_raster
from planner.world.terrain import Heightfield, heightfield_of

REQUIRED = ("x", "y", "hub_height", "rotor_radius", "yaw_deg")
OPTIONAL = {"tower_radius": 1.2, "rotor_deg": 0.0}
HALF = 1.5  # half side of every region cube, m
GAP = 2.0  # clearance between a region and the turbine part it looks at, m


@dataclass(frozen=True, slots=True, kw_only=True)
class TurbineRow:
    """One CSV row: position (x, y), sizes in metres, angles in degrees, its CSV line."""

    line: int
    x: float
    y: float
    hub_height: float
    rotor_radius: float
    yaw_deg: float
    tower_radius: float = 1.2
    rotor_deg: float = 0.0


def _number(text: str | None, file: str, *, line: int, col: str, positive: bool) -> float:
    try:
        v = float(text if text is not None else "")
    except ValueError:
        v = math.nan
    if not math.isfinite(v) or positive and v <= 0:
        want = "a number > 0" if positive else "a finite number"
        raise SceneError(f"must be {want}, got {text!r}", file=file, field=f"line {line}: {col}")
    return v


def read_turbines(path: str | Path) -> list[TurbineRow]:
    """Read a turbines CSV (see the module docstring); raises ``SceneError`` naming file/line."""
    file = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise SceneError(f"cannot read the CSV file: {exc}", file=file) from None
    if not rows:
        raise SceneError("empty file (needs a header row)", file=file)
    header = [h.strip().lower() for h in rows[0]]
    header = ["yaw_deg" if h == "yaw" else h for h in header]
    for col in REQUIRED:
        if col not in header:
            raise SceneError(
                f"missing column {col!r} (columns: {', '.join(header) or 'none'}; needs "
                f"{', '.join(REQUIRED)})",
                file=file,
                field="line 1",
            )
    out = []
    for n, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise SceneError(
                f"has {len(row)} values, the header has {len(header)}", file=file, field=f"line {n}"
            )
        cells = dict(zip(header, (c.strip() for c in row)))
        kw = {
            c: _number(cells[c], file, line=n, col=c, positive=c in ("hub_height", "rotor_radius"))
            for c in REQUIRED
        }
        for c, default in OPTIONAL.items():
            kw[c] = _number(cells[c], file, line=n, col=c, positive=True) if cells.get(c) else default
        out.append(TurbineRow(line=n, **kw))
    if not out:
        raise SceneError("no turbine rows after the header", file=file)
    return out


def _turbine_regions(t: TurbineRow, base: np.ndarray, hf: Heightfield) -> Iterator[tuple]:
    """(label, min, max) of the five regions around turbine ``t`` standing at ``base``."""
    yaw = math.radians(t.yaw_deg)
    u = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    v = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
    tr = t.tower_radius
    hub = base + np.array([0.0, 0.0, t.hub_height])
    side = tr + GAP + HALF
    yield "front", *region_box(hub + (3.5 * tr + 0.2 + GAP + HALF) * u, HALF)
    yield "back", *region_box(hub - side * u, HALF)
    yield "left", *region_box(hub + tr * u + side * v, HALF)
    yield "right", *region_box(hub + tr * u - side * v, HALF)
    foot = base + side * u
    lo, hi = foot[:2] - HALF, foot[:2] + HALF
    sl = hf.cells_overlapping(lo, hi)
    ground = float(hf.cell_max[sl].max()) if sl is not None else float(hf.heights.max())
    yield "base", *region_box(np.array([foot[0], foot[1], ground + 0.5 + HALF]), HALF)


def survey_document(
    dem: str | Path,
    turbines: str | Path,
    *,
    out_dir: str | Path = ".",
    drones: int = 2,
    name: str = "survey",
    footprint: Box | None = None,
) -> dict[str, Any]:
    """The survey scene document for a DEM file and a turbines CSV.

    Args:
        dem: GeoTIFF (``.tif``/``.tiff``) or ``.npy`` heights (see ``scenes/README.md``).
        turbines: the CSV file (columns in the module docstring).
        out_dir: folder the scene will be saved in (the DEM path is written relative to it).
        drones: number of drones (1..16), named x, y, z, w, v, u, s, t, p, q, r, m, n, o, j, k.
        name: scene name (``[a-z0-9-]+``).
        footprint: the DEM's 2D footprint in scene metres; required for a ``.npy`` and for a
            GeoTIFF whose CRS is not projected in metres, else taken from the GeoTIFF.

    Raises:
        SceneError: naming the DEM or the CSV file (and its line) and what is wrong.
    """
    if not 1 <= drones <= len(DRONE_NAMES):
        raise SceneError(f"must be 1..{len(DRONE_NAMES)}, got {drones}", field="--drones")
    try:
        raster = read_raster(Path(dem))
    except AssetError as exc:
        raise SceneError(str(exc), file=str(dem)) from None
    fp = footprint or raster.footprint
    if fp is None:
        problem = raster.crs_problem or "is a NumPy array without placement"
        raise SceneError(f"{problem}: give the footprint (--footprint)", file=str(dem))
    rows = read_turbines(turbines)
    h = raster.heights
    hf = heightfield_of(HeightmapObstacle(index=0, footprint=fp, heights=h), float(h.min()))
    tops: list[float] = []
    parts: list[dict[str, Any]] = []
    regions: list[dict[str, Any]] = []
    for k, t in enumerate(rows):
        reach = t.rotor_radius + 3.5 * t.tower_radius + GAP + 2 * HALF + 0.5
        inner = Box.of(np.array([t.x, t.y]) - reach, np.array([t.x, t.y]) + reach)
        if not fp.contains_box(inner):
            raise SceneError(
                f"turbine at ({t.x:g}, {t.y:g}) is off the terrain: it and its regions "
                f"({reach:.1f} m around) must lie inside the DEM footprint "
                f"[{fp.lo[0]:g}, {fp.lo[1]:g}]..[{fp.hi[0]:g}, {fp.hi[1]:g}]",
                file=str(turbines),
                field=f"line {t.line}: x, y",
            )
        r = t.tower_radius
        z = hf.min_under((t.x - r, t.y - r), (t.x + r, t.y + r)) - 0.5
        base = np.array([t.x, t.y, round(z, 2)])
        parts.append(
            {"type": "turbine", "position": [t.x, t.y, round(z, 2)], "hub_height": t.hub_height}
            | {"rotor_radius": t.rotor_radius, "tower_radius": r, "yaw_deg": t.yaw_deg}
            | {"rotor_deg": t.rotor_deg}
        )
        tops.append(z + t.hub_height + t.rotor_radius)
        for label, lo, hi in _turbine_regions(t, base, hf):
            regions.append({"name": f"t{k + 1:02d}_{label}", "min": lo, "max": hi})
    zlo = math.floor(min(float(h.min()), min(p["position"][2] for p in parts))) - 1
    start_z = math.ceil(max(float(h.max()), *tops)) + 10.0
    size = [float(v) for v in fp.size]
    names = DRONE_NAMES[:drones]
    robots = []
    for d, (fx, fy) in zip(names, DRONE_SPOTS):
        start = [round(fp.lo[0] + fx * size[0], 2), round(fp.lo[1] + fy * size[1], 2), start_z]
        robots.append({"name": d, "start": start, "radius": 0.2})
    rel = os.path.relpath(Path(dem).resolve(), Path(out_dir).resolve())
    return {
        "version": 1,
        "name": name,
        "description": f"{drones} drone(s) survey {len(rows)} turbine(s) on the DEM {Path(dem).name}: "
        "at one step every region around every turbine must be fully seen by some drone",
        "world": {
            "dimensions": 3,
            "bounds": [[*map(float, fp.lo), zlo], [*map(float, fp.hi), start_z + 10.0]],
        },
        "spec": {"formula": survey_formula(names, [g["name"] for g in regions])},
        "planner": {"method": "fast", "max_depth": survey_depth(max(size))},
        "robots": robots,
        "regions": regions,
        "obstacles": [
            {"type": "heightmap", "min": [*map(float, fp.lo)], "max": [*map(float, fp.hi)]}
            | {"file": rel},
            *parts,
        ],
    }


def surround_regions(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` (a seeded wind farm, :func:`planner.scene.generate.windfarm`) with five regions
    around each turbine instead of two: the regions and the eq. 10 formula of
    :func:`survey_document`, for the farm's inline terrain and turbines.
    """
    ground = next(o for o in doc["obstacles"] if o["type"] == "heightmap")
    h = np.asarray(ground["heights"], dtype=np.float64)
    fp = Box.of(np.asarray(ground["min"], float), np.asarray(ground["max"], float))
    hf = heightfield_of(HeightmapObstacle(index=0, footprint=fp, heights=h), float(h.min()))
    regions: list[dict[str, Any]] = []
    turbines = [o for o in doc["obstacles"] if o["type"] == "turbine"]
    for k, o in enumerate(turbines):
        x, y, z = o["position"]
        t = TurbineRow(
            line=0,
            x=x,
            y=y,
            hub_height=o["hub_height"],
            rotor_radius=o["rotor_radius"],
            yaw_deg=o["yaw_deg"],
            tower_radius=o["tower_radius"],
            rotor_deg=o["rotor_deg"],
        )
        for label, lo, hi in _turbine_regions(t, np.array([x, y, z], float), hf):
            regions.append({"name": f"t{k + 1:02d}_{label}", "min": lo, "max": hi})
    names = [r["name"] for r in doc["robots"]]
    spec = doc["spec"] | {"formula": survey_formula(names, [g["name"] for g in regions])}
    return doc | {"spec": spec, "regions": regions}
