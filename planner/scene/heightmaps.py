"""Heightmap obstacles of a scene file: inline ``heights``, PNG, GeoTIFF or ``.npy`` ``file``.

:class:`HeightmapFields` is the part of the scene loader (:mod:`planner.scene.load`) that reads
``type = "heightmap"`` tables; every source ends as one (ny, nx) float64 grid, row j at
``y = min_y + j*dy``, in a :class:`planner.core.model.HeightmapObstacle`.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from planner.core.geometry import Box
from planner.core.model import HeightmapObstacle
from planner.scene.assets import AssetError, read_png_heights
from planner.scene.fields import FieldReader, toml_repr
from planner.scene.rasters import GEOTIFF_SUFFIXES, NPY_SUFFIXES, read_raster

KEYS = ("min", "max", "heights", "file", "height_max")


class HeightmapFields(FieldReader):
    """Reads heightmap tables; needs ``base_dir`` (the asset folder) and ``asset()``."""

    base_dir: Path

    def asset(self, rel: str, where: str) -> Path:
        if not rel:
            raise self.err("must not be empty", where)
        p = self.base_dir / rel
        if p.is_dir():
            raise self.err(f"is a directory, expected a file: {str(p)!r}", where)
        if not p.is_file():
            raise self.err(f"file not found: {str(p)!r}", where)
        return p

    def heightmap(self, t: Mapping, index: int, where: str, *, bounds: Box) -> HeightmapObstacle:
        self.table(t, where, required=("type",), optional=KEYS)
        if ("heights" in t) == ("file" in t):
            raise self.err(
                "give either heights (inline grid) or file (PNG, GeoTIFF or .npy), not "
                + ("both" if "file" in t else "neither"),
                f"{where}.heights",
            )
        source = self.string(t["file"], f"{where}.file") if "file" in t else ""
        suffix = Path(source).suffix.lower()
        raster = suffix in GEOTIFF_SUFFIXES + NPY_SUFFIXES
        png = bool(source) and not raster
        if "height_max" in t and not png:
            raise self.err(
                "only used with a PNG file (grayscale scaled to metres)", f"{where}.height_max"
            )
        if png and "height_max" not in t:
            raise self.err("missing (required with a PNG file)", f"{where}.height_max")
        footprint = None
        if "min" in t or "max" in t or suffix not in GEOTIFF_SUFFIXES:
            for key in ("min", "max"):
                if key not in t:
                    raise self.err("missing (required)", f"{where}.{key}")
            footprint = self.box(t, where, 2)
        if not source:
            heights = self.height_grid(t["heights"], f"{where}.heights")
        elif png:
            hmax = self.number(t["height_max"], f"{where}.height_max", positive=True)
            heights = self.png_heights(source, f"{where}.file") * hmax
        else:
            try:
                r = read_raster(self.asset(source, f"{where}.file"))
            except AssetError as exc:
                raise self.err(str(exc), f"{where}.file") from None
            heights = r.heights
            if footprint is None:
                if r.footprint is None:
                    raise self.err(
                        f"missing, and {source!r} {r.crs_problem}: give min and max (the "
                        "footprint in scene metres) or use a GeoTIFF in a projected metre CRS",
                        f"{where}.min",
                    )
                footprint = r.footprint
        zmin = bounds.lo[2]
        low = float(heights.min())
        if low < zmin:
            raise self.err(
                f"heights must not go below the world's min z {toml_repr(zmin)}, got {toml_repr(low)}",
                f"{where}.{'heights' if not source else 'file'}",
            )
        heights.setflags(write=False)
        assert footprint is not None
        return HeightmapObstacle(index=index, footprint=footprint, heights=heights, source=source)

    def height_grid(self, v: Any, where: str) -> np.ndarray:
        rows = self.array(v, where)
        if len(rows) < 2:
            raise self.err(f"needs at least 2 rows (a 2x2 grid), got {len(rows)}", where)
        out: list[list[float]] = []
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

    def png_heights(self, rel: str, where: str) -> np.ndarray:
        """(ny, nx) float64 in [0, 1], row 0 at min y (the image's bottom row)."""
        try:
            return read_png_heights(self.asset(rel, where))
        except AssetError as exc:
            raise self.err(str(exc), where) from None
