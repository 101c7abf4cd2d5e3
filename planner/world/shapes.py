"""Obstacles as closed 3D geometry: triangles plus exact convex pieces, one Solid per obstacle.

Conventions (see ``docs/internals.md``):

- box: 8 vertices, 12 outward triangles, one exact piece (6 unit axis planes).
- heightmap: a closed terrain surface and one exact prism per top triangle
  (:mod:`planner.world.terrain`).
- turbine (axis ``u = (cos yaw, sin yaw, 0)``, ``tr = tower_radius``, hub point
  ``H = position + (0, 0, hub_height)``): tower = 16-gon frustum from the base (radius ``tr``)
  to ``H`` (radius ``0.6 tr``); nacelle = box ``4tr`` along ``u`` by ``2tr`` by ``2tr``, centred at
  ``H + tr u``; hub = box ``tr`` along ``u`` by ``1.5tr`` by ``1.5tr`` centred at the rotor centre
  ``C = H + 3.5tr u``; three blades = boxes in the rotor plane through ``C`` (normal ``u``), radial
  extent ``[0.375tr, rotor_radius]`` from ``C``, chord ``blade_width``, thickness
  ``blade_thickness`` along ``u``; blade k points along ``cos(a) z + sin(a) v`` with
  ``a = rotor_deg + 120 k`` degrees and ``v = (-sin yaw, cos yaw, 0)`` (blade 0 up at 0 degrees).
  Each part is a closed component and an exact convex piece (parts overlap: the solid is their
  union).
- mesh: the given closed mesh (duplicate vertices merged), no pieces, ``exact_pieces=False``;
  an open mesh (``closed = false``) the same with ``surface=True`` (its triangles as they are).

2D scenes allow only boxes, lifted with ``Box.lifted(obstacle=True)``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import ConvexHull

from planner.core.geometry import Box, ConvexPiece, Solid
from planner.core.model import (
    BoxObstacle,
    HeightmapObstacle,
    MeshObstacle,
    Scene,
    TurbineObstacle,
)
from planner.core.pieces import PieceArray
from planner.world.terrain import build_heightfields, heightmap_solid

# Outward triangles of the 8 corners of a box ordered as Box.corners() (index = 4x + 2y + z).
_BOX_FACES = np.array(
    [
        [0, 1, 3],
        [0, 3, 2],  # x = lo
        [4, 6, 7],
        [4, 7, 5],  # x = hi
        [0, 4, 5],
        [0, 5, 1],  # y = lo
        [2, 3, 7],
        [2, 7, 6],  # y = hi
        [0, 2, 6],
        [0, 6, 4],  # z = lo
        [1, 5, 7],
        [1, 7, 3],  # z = hi
    ],
    dtype=np.int64,
)
_AXES = np.eye(3)


def box_planes(lo, hi) -> np.ndarray:
    """(6, 4) unit outward planes of an axis-aligned box."""
    lo = np.asarray(lo, dtype=np.float64)
    hi = np.asarray(hi, dtype=np.float64)
    return np.array(
        [
            [-1, 0, 0, -lo[0]],
            [1, 0, 0, hi[0]],
            [0, -1, 0, -lo[1]],
            [0, 1, 0, hi[1]],
            [0, 0, -1, -lo[2]],
            [0, 0, 1, hi[2]],
        ],
        dtype=np.float64,
    )


def hull_piece(points: np.ndarray, solid: int) -> tuple[ConvexPiece, np.ndarray]:
    """Exact convex piece of a full-dimensional point set, and its outward triangles.

    Returns:
        (piece, faces) with faces (m, 3) int64 indices into ``piece.vertices``.
    """
    pts = np.asarray(points, dtype=np.float64)
    hull = ConvexHull(pts)
    verts = pts[hull.vertices]
    remap = -np.ones(len(pts), dtype=np.int64)
    remap[hull.vertices] = np.arange(len(hull.vertices))
    faces = remap[hull.simplices]
    eq = hull.equations  # n·x + off <= 0, unit n
    # orient every triangle outward
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), eq[:, :3]) < 0
    faces[flip] = faces[flip][:, [0, 2, 1]]
    planes = np.concatenate([eq[:, :3], -eq[:, 3:4]], axis=1)
    _, keep = np.unique(np.round(planes, 9), axis=0, return_index=True)
    planes = planes[np.sort(keep)]
    return ConvexPiece(vertices=verts, planes=planes, solid=solid), faces


def box_solid(index: int, box: Box, *, kind: str = "box") -> Solid:
    """A 3D axis-aligned box as a Solid (12 triangles, one exact piece)."""
    verts = box.corners()
    piece = ConvexPiece(vertices=verts, planes=box_planes(box.lo, box.hi), solid=index)
    return Solid(
        index=index,
        kind=kind,
        vertices=verts,
        faces=_BOX_FACES.copy(),
        pieces=(piece,),
        exact_pieces=True,
        lo=box.lo_arr.copy(),
        hi=box.hi_arr.copy(),
    )


def _oriented_box(centre, axes, half) -> np.ndarray:
    """(8, 3) corners of the box centre + sum(s_i half_i axes_i)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    return np.asarray(centre) + (signs * np.asarray(half)) @ np.asarray(axes)


def turbine_parts(obs: TurbineObstacle) -> list[np.ndarray]:
    """Corner point sets of the six convex parts: tower, nacelle, hub, blade 0..2."""
    tr = obs.tower_radius
    yaw = np.radians(obs.yaw_deg)
    u = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    v = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
    w = np.array([0.0, 0.0, 1.0])
    base = np.asarray(obs.position, dtype=np.float64)
    hub_pt = base + obs.hub_height * w
    ang = 2 * np.pi * np.arange(16) / 16
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(16)], axis=1)
    tower = np.concatenate([base + tr * ring, hub_pt + 0.6 * tr * ring])
    nacelle = _oriented_box(hub_pt + tr * u, np.stack([u, v, w]), [2 * tr, tr, tr])
    rc = hub_pt + 3.5 * tr * u
    hub = _oriented_box(rc, np.stack([u, v, w]), [0.5 * tr, 0.75 * tr, 0.75 * tr])
    parts = [tower, nacelle, hub]
    r0 = 0.375 * tr
    for k in range(3):
        a = np.radians(obs.rotor_deg + 120.0 * k)
        d = np.cos(a) * w + np.sin(a) * v
        chord = np.cross(u, d)
        mid = rc + d * (r0 + obs.rotor_radius) / 2
        half = [obs.blade_thickness / 2, (obs.rotor_radius - r0) / 2, obs.blade_width / 2]
        parts.append(_oriented_box(mid, np.stack([u, d, chord]), half))
    return parts


def turbine_solid(obs: TurbineObstacle) -> Solid:
    """Tower, nacelle, hub and three blades: six closed components, six exact pieces."""
    verts, faces, pieces = [], [], []
    off = 0
    for pts in turbine_parts(obs):
        piece, f = hull_piece(pts, obs.index)
        pieces.append(piece)
        verts.append(piece.vertices)
        faces.append(f + off)
        off += len(piece.vertices)
    v = np.concatenate(verts)
    return Solid(
        index=obs.index,
        kind="turbine",
        vertices=v,
        faces=np.concatenate(faces),
        pieces=tuple(pieces),
        exact_pieces=True,
        lo=v.min(0),
        hi=v.max(0),
    )


def mesh_solid(obs: MeshObstacle) -> Solid:
    """The mesh with duplicate vertices merged (a closed one made outward); no pieces."""
    verts = np.asarray(obs.vertices, dtype=np.float64)
    faces = np.asarray(obs.faces, dtype=np.int64)
    uniq, inverse = np.unique(verts, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = faces[keep]
    tri = uniq[faces]
    if obs.closed and np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() < 0:
        faces = faces[:, ::-1].copy()  # inward-oriented: flip so every solid is outward
    return Solid(
        index=obs.index,
        kind="mesh",
        vertices=uniq,
        faces=faces,
        pieces=(),
        exact_pieces=False,
        lo=uniq.min(0),
        hi=uniq.max(0),
        surface=not obs.closed,
    )


def build_solids(scene: Scene) -> tuple[Solid, ...]:
    """One Solid per obstacle of the scene, in 3D (2D boxes lifted), in obstacle order.

    Raises:
        ValueError: a non-box obstacle in a 2D scene, or an unknown obstacle type.
    """
    hfs = build_heightfields(scene)
    out: list[Solid] = []
    for k, obs in enumerate(scene.obstacles):
        if scene.dimensions == 2 and not isinstance(obs, BoxObstacle):
            raise ValueError(f"obstacles[{k}]: only box obstacles are allowed in 2D")
        if isinstance(obs, BoxObstacle):
            out.append(box_solid(k, obs.box.lifted(obstacle=True)))
        elif isinstance(obs, HeightmapObstacle):
            out.append(heightmap_solid(obs, hfs[k]))
        elif isinstance(obs, TurbineObstacle):
            out.append(turbine_solid(obs))
        elif isinstance(obs, MeshObstacle):
            out.append(mesh_solid(obs))
        else:
            raise ValueError(f"obstacles[{k}]: unknown obstacle type {type(obs).__name__}")
        if out[-1].index != k:
            out[-1] = _reindexed(out[-1], k)
    return tuple(out)


def _reindexed(s: Solid, k: int) -> Solid:
    pieces: Sequence[ConvexPiece] = (
        s.pieces.with_solid(k)
        if isinstance(s.pieces, PieceArray)
        else tuple(ConvexPiece(vertices=p.vertices, planes=p.planes, solid=k) for p in s.pieces)
    )
    return Solid(
        index=k,
        kind=s.kind,
        vertices=s.vertices,
        faces=s.faces,
        pieces=pieces,
        exact_pieces=s.exact_pieces,
        lo=s.lo,
        hi=s.hi,
        surface=s.surface,
    )
