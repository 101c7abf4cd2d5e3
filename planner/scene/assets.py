"""Readers for the asset files a scene names: grayscale PNG heightmaps and meshes.

Both raise :class:`AssetError` with a short reason; the scene loader adds the file and field.
"""

from __future__ import annotations

import contextlib
import logging
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np

MESH_SUFFIXES = (".obj", ".stl", ".ply", ".glb", ".gltf", ".off")


class AssetError(Exception):
    """An asset file is missing, unreadable or unusable (message: the reason)."""


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """Keep library log records and warnings off stderr while reading a user's asset."""
    log = logging.getLogger("trimesh")
    old = log.level
    log.setLevel(logging.CRITICAL + 1)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            yield
    finally:
        log.setLevel(old)


def read_png_heights(path: Path) -> np.ndarray:
    """Grayscale PNG as heights in [0, 1].

    Args:
        path: 8-bit (mode ``L``) or 16-bit (``I;16``) grayscale image.

    Returns:
        (ny, nx) float64, pixel value / its maximum (255 or 65535); row 0 is the image's
        bottom row (min y), i.e. the image's top row is max y.
    """
    from PIL import Image, UnidentifiedImageError

    try:
        with _quiet(), Image.open(path) as im:
            im.load()
            mode = im.mode
            arr = np.asarray(im)
    except (
        OSError,
        UnidentifiedImageError,
        ValueError,
        SyntaxError,
        Image.DecompressionBombError,
    ) as exc:
        raise AssetError(f"cannot read the image: {exc}") from None
    if mode == "L":
        maxval = 255.0
    elif mode in ("I;16", "I;16B", "I;16L", "I"):
        maxval = 65535.0
    else:
        raise AssetError(f"must be an 8- or 16-bit grayscale PNG, got image mode {mode}")
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] < 2 or arr.shape[1] < 2:
        raise AssetError(f"image must be at least 2x2 pixels, got {arr.shape[::-1]}")
    if arr.min() < 0 or arr.max() > maxval:
        raise AssetError(f"pixel values must lie in [0, {maxval:.0f}]")
    return arr[::-1] / maxval


def read_mesh(path: Path, *, closed: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """A triangle mesh through trimesh, duplicate vertices merged, degenerate faces dropped.

    Args:
        path: the mesh file.
        closed: require a watertight mesh enclosing a volume (made outward-oriented); with
            False, any non-empty set of triangles (open surfaces) is accepted as it is.

    Returns:
        vertices (n, 3) float64 and faces (m, 3) int64.

    Raises:
        AssetError: unsupported suffix, unreadable, empty, or (closed) not watertight or no
            volume.
    """
    import trimesh

    if path.suffix.lower() not in MESH_SUFFIXES:
        raise AssetError(
            f"unsupported mesh format {path.suffix!r} (use one of {', '.join(MESH_SUFFIXES)})"
        )
    try:
        with _quiet():
            mesh = trimesh.load(str(path), force="mesh", process=True)
    except Exception as exc:  # trimesh raises many exception types on bad files
        raise AssetError(f"cannot read the mesh {str(path)!r}: {exc}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise AssetError(f"no triangles in the mesh {str(path)!r}")
    with _quiet():
        if not np.all(np.isfinite(mesh.vertices)):
            raise AssetError("the mesh has non-finite vertex coordinates")
        mesh.merge_vertices()
        mesh.update_faces(mesh.nondegenerate_faces())
        mesh.remove_unreferenced_vertices()
        if len(mesh.faces) == 0:
            raise AssetError(f"no non-degenerate triangles in the mesh {str(path)!r}")
        if closed:
            _make_solid(mesh, path)
    return np.array(mesh.vertices, dtype=np.float64), np.array(mesh.faces, dtype=np.int64)


def _make_solid(mesh, path: Path) -> None:
    """Check that a closed mesh encloses a volume and orient it outward (in place)."""
    import trimesh

    if not mesh.is_watertight:
        raise AssetError(
            f"mesh {str(path)!r} is not closed (watertight): every edge must be shared by "
            "exactly two triangles; set closed = false to use its triangles as open surfaces"
        )
    if not mesh.is_winding_consistent:
        trimesh.repair.fix_winding(mesh)
    if mesh.volume < 0:
        mesh.invert()
    if not mesh.is_winding_consistent or not mesh.volume > 0:
        raise AssetError(
            f"mesh {str(path)!r} does not enclose a volume; set closed = false to use its "
            "triangles as open surfaces"
        )
