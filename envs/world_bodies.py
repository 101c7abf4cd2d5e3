"""The PyBullet side of a scene: the client, the obstacles as static bodies, the camera.

Obstacles are static collision bodies (mass 0) built from the planner's solids.

Boxes become ``GEOM_BOX`` shapes; every other solid (terrain, meshes, turbines) becomes one
static concave triangle mesh (``GEOM_MESH`` with ``vertices=``/``indices=`` and
``GEOM_FORCE_CONCAVE_TRIMESH``) with the solid's exact triangles, so the simulator collides with
the same surfaces the planner reasons about. PyBullet refuses a mesh shape of more than about
130k vertices, so a larger surface (a 1024 x 1024 terrain, a big scanned mesh) becomes several
static bodies of at most ``MESH_CHUNK`` consecutive triangles each: the same triangles.
"""

from __future__ import annotations

import logging
import os
import sys
from collections.abc import Sequence

import numpy as np
import pybullet as p

from planner.core.geometry import Solid

_log = logging.getLogger(__name__)

MESH_CHUNK = 32768  # triangles per PyBullet mesh body (<= 98,304 vertices: PyBullet takes 131,072)

COLORS = {
    "box": (0.62, 0.62, 0.66, 1.0),
    "heightmap": (0.35, 0.55, 0.3, 1.0),
    "mesh": (0.7, 0.6, 0.5, 1.0),
    "turbine": (0.92, 0.92, 0.95, 1.0),
}


def build_bodies(client: int, solids: Sequence[Solid], *, visual: bool = True) -> dict[int, str]:
    """Create one static body per solid.

    Args:
        client: PyBullet physics client id.
        solids: 3D solids (``planner.world.World.solids``), 2D scenes already lifted.
        visual: also create visual shapes (needed for rendering).

    Returns:
        body id -> obstacle name (``"obstacle <index>"``, the scene's obstacle index).
    """
    out: dict[int, str] = {}
    for solid in solids:
        if _is_axis_box(solid):
            out[_body(client, solid, visual=visual)] = solid.name
            continue
        faces = np.asarray(solid.faces, dtype=np.int64)
        for s in range(0, len(faces), MESH_CHUNK):
            chunk = faces[s : s + MESH_CHUNK]
            used, local = np.unique(chunk, return_inverse=True)  # this chunk's vertices only
            verts = np.asarray(solid.vertices, dtype=np.float64)[used]
            body = _mesh_body(client, verts, local.reshape(-1, 3), kind=solid.kind, visual=visual)
            out[body] = solid.name
    return out


def _is_axis_box(solid: Solid) -> bool:
    if solid.kind != "box" or len(solid.vertices) != 8:
        return False
    v = np.asarray(solid.vertices, dtype=np.float64)
    lo, hi = v.min(axis=0), v.max(axis=0)
    on_corner = np.all(np.isclose(v, lo) | np.isclose(v, hi), axis=1)
    return bool(np.all(on_corner))


def _body(client: int, solid: Solid, *, visual: bool) -> int:
    color = COLORS.get(solid.kind, (0.6, 0.6, 0.6, 1.0))
    if _is_axis_box(solid):
        v = np.asarray(solid.vertices, dtype=np.float64)
        lo, hi = v.min(axis=0), v.max(axis=0)
        half = ((hi - lo) / 2.0).tolist()
        centre = ((hi + lo) / 2.0).tolist()
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=half, physicsClientId=client)
        vis = (
            p.createVisualShape(
                p.GEOM_BOX, halfExtents=half, rgbaColor=color, physicsClientId=client
            )
            if visual
            else -1
        )
        return p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=col,
            baseVisualShapeIndex=vis,
            basePosition=centre,
            physicsClientId=client,
        )
    verts = np.asarray(solid.vertices, dtype=np.float64)
    faces = np.asarray(solid.faces, dtype=np.int64)
    return _mesh_body(client, verts, faces, kind=solid.kind, visual=visual)


def _mesh_body(
    client: int, verts: np.ndarray, faces: np.ndarray, *, kind: str, visual: bool
) -> int:
    """One static concave triangle-mesh body: (n, 3) float64 vertices, (m, 3) int64 faces."""
    color = COLORS.get(kind, (0.6, 0.6, 0.6, 1.0))
    centre = (verts.min(axis=0) + verts.max(axis=0)) / 2.0
    local = (verts - centre).tolist()
    indices = faces.reshape(-1).tolist()
    col = p.createCollisionShape(
        p.GEOM_MESH,
        vertices=local,
        indices=indices,
        flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
        physicsClientId=client,
    )
    vis = -1
    if visual:
        vis = p.createVisualShape(
            p.GEOM_MESH, vertices=local, indices=indices, rgbaColor=color, physicsClientId=client
        )
    return p.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=col,
        baseVisualShapeIndex=vis,
        basePosition=centre.tolist(),
        physicsClientId=client,
    )


def connect(*, gui: bool = False) -> int:
    """A new PyBullet client: the GUI when asked and a display exists, else DIRECT (PyBullet
    ends the whole process when its GUI cannot reach an X server; one GUI per process).
    """
    headless = sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    )
    if gui and not headless:
        client = p.connect(p.GUI)
        if client >= 0:
            return client
        _log.info("PyBullet GUI unavailable (one per process); using DIRECT")
    elif gui:
        _log.info("no display for the PyBullet GUI; using DIRECT")
    return p.connect(p.DIRECT)


def camera_image(client: int, target, dist: float, *, size=(320, 240), far: float = 100.0):
    """(H, W, 3) uint8 TinyRenderer image looking at ``target`` (3,) m from ``dist`` m,
    yaw 45 deg, pitch -35 deg, 60 deg vertical field of view; ``size`` is (W, H).
    """
    w, h = int(size[0]), int(size[1])
    view = p.computeViewMatrixFromYawPitchRoll(
        [float(v) for v in target], float(dist), 45.0, -35.0, 0.0, 2, physicsClientId=client
    )
    proj = p.computeProjectionMatrixFOV(60.0, w / h, 0.05, float(far), physicsClientId=client)
    img = p.getCameraImage(w, h, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=client)
    rgba = np.asarray(img[2], dtype=np.uint8).reshape(h, w, 4)
    return np.ascontiguousarray(rgba[:, :, :3])
