"""Readers for terrain rasters: GeoTIFF DEMs (through rasterio) and NumPy ``.npy`` grids.

Both return heights in the scene's convention (row j at ``y = min_y + j*dy``, column i at
``x = min_x + i*dx``), float64, every cell finite, at least 2 x 2; a GeoTIFF also gives the
footprint its affine transform places the pixel centres on, when its CRS is projected in metres.
Problems raise :class:`planner.scene.assets.AssetError` with a reason naming the raster file;
the scene loader adds the scene file and the field.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from planner.core.geometry import Box
from planner.scene.assets import AssetError

GEOTIFF_SUFFIXES = (".tif", ".tiff")
NPY_SUFFIXES = (".npy",)


@dataclass(frozen=True, slots=True, kw_only=True)
class Raster:
    """Heights read from a raster file.

    Attributes:
        heights: (ny, nx) float64, row j at min y + j dy (south to north), finite.
        footprint: the 2D box the grid vertices span as the file places them, or None when
            the file carries no usable placement (a ``.npy``, or a GeoTIFF whose CRS is not
            projected in metres: ``crs_problem`` says why).
        crs_problem: why a GeoTIFF's own footprint cannot be used ("" when it can).
    """

    heights: np.ndarray
    footprint: Box | None = None
    crs_problem: str = ""


def _checked(arr: np.ndarray, path: Path, nodata: float | None = None) -> np.ndarray:
    """(ny, nx) float64 copy of a 2D real array with every cell finite and not ``nodata``."""
    name = str(path)
    if arr.ndim != 2:
        raise AssetError(f"{name!r}: must be a 2D grid of heights, got shape {arr.shape}")
    if arr.shape[0] < 2 or arr.shape[1] < 2:
        raise AssetError(f"{name!r}: needs at least 2x2 heights, got shape {arr.shape}")
    if not (np.issubdtype(arr.dtype, np.integer) or np.issubdtype(arr.dtype, np.floating)):
        raise AssetError(f"{name!r}: heights must be real numbers, got dtype {arr.dtype}")
    h = np.asarray(arr, dtype=np.float64)
    bad = ~np.isfinite(h)
    if nodata is not None and np.isfinite(nodata):
        bad |= h == nodata
    n_bad = int(np.count_nonzero(bad))
    if n_bad:
        r, c = (int(v) for v in np.argwhere(bad)[0])
        what = f"nodata ({nodata:g}) or non-finite" if nodata is not None else "non-finite"
        raise AssetError(
            f"{name!r}: {n_bad} {what} height cell(s), first at row {r}, column {c} of the "
            "file (fill the holes before using it as terrain)"
        )
    return np.ascontiguousarray(h)


def read_npy_heights(path: Path) -> Raster:
    """A ``.npy`` 2D array: row j at ``y = min_y + j*dy`` (as inline ``heights``); no footprint."""
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as exc:
        raise AssetError(f"cannot read the NumPy array {str(path)!r}: {exc}") from None
    if not isinstance(arr, np.ndarray):
        raise AssetError(f"{str(path)!r}: must hold one array (np.save), not an archive")
    return Raster(heights=_checked(arr, path))


def _metre_crs_problem(crs: object) -> str:
    """The empty string when ``crs`` is a projected CRS in metres, else the reason it is not."""
    from rasterio.errors import CRSError

    if crs is None:
        return "has no CRS"
    if not getattr(crs, "is_projected", False):
        kind = "a geographic CRS (degrees)" if getattr(crs, "is_geographic", False) else "a CRS"
        return f"has {kind} {crs}, not a projected CRS in metres"
    try:
        unit, factor = crs.linear_units_factor  # type: ignore[attr-defined]
    except CRSError:
        return f"has a CRS {crs} without linear units"
    if abs(float(factor) - 1.0) > 1e-12:
        return f"has a CRS {crs} in {unit} ({factor} m), not metres"
    return ""


def read_geotiff_heights(path: Path) -> Raster:
    """Band 1 of a GeoTIFF as absolute heights in metres; row 0 of the file is north (max y).

    The grid vertices are the pixel centres: with a north-up transform ``(a, 0, c, 0, e, f)``
    (``a > 0 > e``), column i lies at ``x = c + (i + 0.5) a`` and file row r at
    ``y = f + (r + 0.5) e``. Rotated or south-up transforms are refused.
    """
    import rasterio
    from rasterio.errors import RasterioError

    name = str(path)
    try:
        with rasterio.open(path) as src:
            if src.count < 1:
                raise AssetError(f"{name!r}: the GeoTIFF has no band")
            band = src.read(1)
            nodata = src.nodata
            t = src.transform
            crs = src.crs
    except RasterioError as exc:
        raise AssetError(f"cannot read the GeoTIFF {name!r}: {exc}") from None
    heights = _checked(band, path, nodata)[::-1].copy()  # file row 0 is north: flip to south-up
    problem = _metre_crs_problem(crs)
    if t.b != 0 or t.d != 0 or not (t.a > 0 > t.e):
        problem = problem or f"has a rotated or not north-up transform {tuple(t)[:6]}"
    footprint = None
    if not problem:
        ny, nx = heights.shape
        lo = (t.c + 0.5 * t.a, t.f + (ny - 0.5) * t.e)
        hi = (t.c + (nx - 0.5) * t.a, t.f + 0.5 * t.e)
        footprint = Box(lo, hi)
    return Raster(heights=heights, footprint=footprint, crs_problem=problem)


def read_raster(path: Path) -> Raster:
    """Dispatch on the suffix: ``.tif``/``.tiff`` (GeoTIFF) or ``.npy``."""
    suffix = path.suffix.lower()
    if suffix in GEOTIFF_SUFFIXES:
        return read_geotiff_heights(path)
    if suffix in NPY_SUFFIXES:
        return read_npy_heights(path)
    raise AssetError(f"{str(path)!r}: not a raster suffix (use .tif, .tiff or .npy)")
