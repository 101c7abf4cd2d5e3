"""Obstacles as closed 3D geometry: triangles plus exact convex pieces, one Solid per obstacle.

Conventions (see ``docs/internals.md``):

- box: 8 vertices, 12 outward triangles, one exact piece (6 unit axis planes).
- heightmap: ``heights[j][i]`` is the surface height at ``x = min_x + i*dx``, ``y = min_y + j*dy``;
  each grid square is split along its (i, j)-(i+1, j+1) diagonal. The solid is everything below
  the surface over the footprint, down to the bottom ``zbot = min(world min z, min height) - 1``
  (one metre under the world, so no prism is ever flat; inside the world this is exactly "down
  to the world's min z"). Closed surface: top grid, four side skirts, a bottom fan. Pieces: one
  triangular prism per top triangle (top triangle down to ``zbot``), exact.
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
- mesh: the given closed mesh (duplicate vertices merged), no pieces, ``exact_pieces=False``.

2D scenes allow only boxes, lifted with ``Box.lifted(obstacle=True)``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull

from planner.geometry import Box, ConvexPiece, Solid
from planner.scene import (
    BoxObstacle,
    HeightmapObstacle,
    MeshObstacle,
    Scene,
    TurbineObstacle,
)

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


@dataclass(frozen=True, slots=True, kw_only=True)
class Heightfield:
    """Terrain surface on a regular grid (the heightmap's data, for fast vectorised queries).

    Attributes:
        solid: index of the heightmap solid.
        x0, y0: grid origin (footprint min), metres.
        dx, dy: grid spacing, metres.
        heights: (ny, nx) float64 surface heights, row j at ``y0 + j dy``, column i at ``x0 + i dx``.
        cell_min, cell_max: (ny-1, nx-1) float64 min / max height of each grid square.
        zbot: bottom of the solid.
    """

    solid: int
    x0: float
    y0: float
    dx: float
    dy: float
    heights: np.ndarray = field(repr=False)
    cell_min: np.ndarray = field(repr=False)
    cell_max: np.ndarray = field(repr=False)
    zbot: float = 0.0

    @property
    def nx(self) -> int:
        return int(self.heights.shape[1])

    @property
    def ny(self) -> int:
        return int(self.heights.shape[0])

    @property
    def footprint(self) -> Box:
        """2D footprint (x, y)."""
        return Box(
            (self.x0, self.y0),
            (self.x0 + (self.nx - 1) * self.dx, self.y0 + (self.ny - 1) * self.dy),
        )

    def height_at(self, x, y) -> np.ndarray:
        """Surface height at (x, y), vectorised; ``-inf`` outside the (closed) footprint."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        gx = (x - self.x0) / self.dx
        gy = (y - self.y0) / self.dy
        inside = (gx >= 0) & (gx <= self.nx - 1) & (gy >= 0) & (gy <= self.ny - 1)
        i = np.clip(np.floor(gx), 0, self.nx - 2).astype(np.int64)
        j = np.clip(np.floor(gy), 0, self.ny - 2).astype(np.int64)
        fx = np.clip(gx - i, 0.0, 1.0)
        fy = np.clip(gy - j, 0.0, 1.0)
        h = self.heights
        h00, h10, h01, h11 = h[j, i], h[j, i + 1], h[j + 1, i], h[j + 1, i + 1]
        lower = fx >= fy  # triangle (i,j), (i+1,j), (i+1,j+1)
        z = np.where(
            lower,
            h00 + fx * (h10 - h00) + fy * (h11 - h10),
            h00 + fy * (h01 - h00) + fx * (h11 - h01),
        )
        return np.where(inside, z, -np.inf)

    def height_at_point(self, x: float, y: float) -> float:
        """Scalar ``height_at`` (no numpy overhead)."""
        gx = (x - self.x0) / self.dx
        gy = (y - self.y0) / self.dy
        if not (0 <= gx <= self.nx - 1 and 0 <= gy <= self.ny - 1):
            return -np.inf
        i = min(int(gx), self.nx - 2)
        j = min(int(gy), self.ny - 2)
        fx, fy = min(gx - i, 1.0), min(gy - j, 1.0)
        h = self.heights
        h00, h11 = float(h[j, i]), float(h[j + 1, i + 1])
        if fx >= fy:
            h10 = float(h[j, i + 1])
            return h00 + fx * (h10 - h00) + fy * (h11 - h10)
        h01 = float(h[j + 1, i])
        return h00 + fy * (h01 - h00) + fx * (h11 - h01)

    def cells_overlapping(self, lo, hi) -> tuple[slice, slice] | None:
        """Index ranges (rows j, columns i) of grid squares meeting the closed 2D box [lo, hi]."""
        # square i spans [x0 + i dx, x0 + (i+1) dx]: it meets [lo, hi] iff gl - 1 <= i <= gh
        # (in grid units); a 1e-9 slack keeps boxes on grid lines conservative
        eps = 1e-9
        i0 = max(int(np.ceil((lo[0] - self.x0) / self.dx - 1 - eps)), 0)
        i1 = min(int(np.floor((hi[0] - self.x0) / self.dx + eps)) + 1, self.nx - 1)
        j0 = max(int(np.ceil((lo[1] - self.y0) / self.dy - 1 - eps)), 0)
        j1 = min(int(np.floor((hi[1] - self.y0) / self.dy + eps)) + 1, self.ny - 1)
        if i0 >= i1 or j0 >= j1:
            return None
        return slice(j0, j1), slice(i0, i1)

    def min_under(self, lo, hi) -> float:
        """A lower bound of the surface height over the 2D box [lo, hi] (``-inf`` if it leaves the
        footprint): the terrain column ``[lo, hi] x [zbot, min_under]`` lies inside the solid."""
        fp = self.footprint
        if not fp.contains_box(Box.of(lo[:2], hi[:2])):
            return -np.inf
        sl = self.cells_overlapping(lo, hi)
        if sl is None:
            return -np.inf
        return float(self.cell_min[sl].min())

    def contains(self, points: np.ndarray) -> np.ndarray:
        """(n,) bool: the (n, 3) points lie in the closed solid below the surface."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(p) == 1:
            x, y, z = (float(v) for v in p[0])
            return np.array([self.zbot <= z <= self.height_at_point(x, y)])
        out = (p[:, 2] >= self.zbot) & (p[:, 2] <= self.heights.max())
        if out.any():
            m = np.flatnonzero(out)
            out[m] = p[m, 2] <= self.height_at(p[m, 0], p[m, 1])
        return out


def plane_rows(normals: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(k, 4) planes (n, d) with unit outward n through the given points: ``n·x <= d``."""
    n = np.asarray(normals, dtype=np.float64)
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    d = np.einsum("...i,...i->...", n, np.asarray(points, dtype=np.float64))
    return np.concatenate([n, d[..., None]], axis=-1)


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


def heightfield_of(obs: HeightmapObstacle, zmin_world: float) -> Heightfield:
    """The Heightfield of a heightmap obstacle (see the module docstring for ``zbot``)."""
    h = np.asarray(obs.heights, dtype=np.float64)
    ny, nx = h.shape
    if nx < 2 or ny < 2:
        raise ValueError(
            f"obstacles[{obs.index}].heights: need at least 2x2 samples, got {h.shape}"
        )
    fp = obs.footprint
    dx = (fp.hi[0] - fp.lo[0]) / (nx - 1)
    dy = (fp.hi[1] - fp.lo[1]) / (ny - 1)
    quad = np.stack([h[:-1, :-1], h[:-1, 1:], h[1:, :-1], h[1:, 1:]])
    return Heightfield(
        solid=obs.index,
        x0=float(fp.lo[0]),
        y0=float(fp.lo[1]),
        dx=float(dx),
        dy=float(dy),
        heights=h,
        cell_min=quad.min(axis=0),
        cell_max=quad.max(axis=0),
        zbot=float(min(zmin_world, h.min()) - 1.0),
    )


def heightmap_solid(obs: HeightmapObstacle, hf: Heightfield) -> Solid:
    """Closed terrain surface and one exact triangular prism per top triangle."""
    h, ny, nx, zb = hf.heights, hf.ny, hf.nx, hf.zbot
    xs = hf.x0 + hf.dx * np.arange(nx)
    ys = hf.y0 + hf.dy * np.arange(ny)
    gx, gy = np.meshgrid(xs, ys)  # (ny, nx)
    top = np.stack([gx.ravel(), gy.ravel(), h.ravel()], axis=1)
    vid = np.arange(nx * ny).reshape(ny, nx)
    v00, v10 = vid[:-1, :-1].ravel(), vid[:-1, 1:].ravel()
    v01, v11 = vid[1:, :-1].ravel(), vid[1:, 1:].ravel()
    lower = np.stack([v00, v10, v11], axis=1)
    upper = np.stack([v00, v11, v01], axis=1)
    top_faces = np.stack([lower, upper], axis=1).reshape(-1, 3)  # per square: lower, upper
    # boundary ring (counter-clockwise seen from above) of top vertex ids
    ring = np.concatenate(
        [
            vid[0, :],
            vid[1:, -1],
            vid[-1, -2::-1],
            vid[-2:0:-1, 0],
        ]
    )
    nb = len(ring)
    bottom = top[ring].copy()
    bottom[:, 2] = zb
    b0 = nx * ny
    centre = np.array([[hf.x0 + (nx - 1) * hf.dx / 2, hf.y0 + (ny - 1) * hf.dy / 2, zb]])
    cid = b0 + nb
    k = np.arange(nb)
    kn = (k + 1) % nb
    ta, tb = ring[k], ring[kn]
    ba, bb = b0 + k, b0 + kn
    # skirt: outward for a CCW ring means (a, b_bottom... ) ordering below
    skirt = np.concatenate([np.stack([ta, ba, bb], 1), np.stack([ta, bb, tb], 1)])
    fan = np.stack([np.full(nb, cid), bb, ba], axis=1)
    verts = np.concatenate([top, bottom, centre])
    faces = np.concatenate([top_faces, skirt, fan]).astype(np.int64)
    pieces = _prisms(top[top_faces], zb, obs.index)
    lo = np.array([hf.x0, hf.y0, zb])
    hi = np.array([xs[-1], ys[-1], h.max()])
    return Solid(
        index=obs.index,
        kind="heightmap",
        vertices=verts,
        faces=faces,
        pieces=pieces,
        exact_pieces=True,
        lo=lo,
        hi=hi,
    )


def _prisms(tris: np.ndarray, zb: float, solid: int) -> tuple[ConvexPiece, ...]:
    """One prism per (m, 3, 3) counter-clockwise (from above) top triangle, down to ``zb``."""
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    n_top = np.cross(b - a, c - a)
    top = plane_rows(n_top, a)
    bot = np.tile(np.array([0.0, 0.0, -1.0, -zb]), (len(tris), 1))
    sides = []
    for p, q in ((a, b), (b, c), (c, a)):
        e = q - p
        sides.append(plane_rows(np.stack([e[:, 1], -e[:, 0], np.zeros(len(e))], 1), p))
    planes = np.stack([top, bot, *sides], axis=1)  # (m, 5, 4)
    low = tris.copy()
    low[:, :, 2] = zb
    verts = np.concatenate([tris, low], axis=1)  # (m, 6, 3)
    return tuple(
        ConvexPiece(vertices=verts[t], planes=planes[t], solid=solid) for t in range(len(tris))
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
    """The closed mesh with duplicate vertices merged (and made outward); no pieces."""
    verts = np.asarray(obs.vertices, dtype=np.float64)
    faces = np.asarray(obs.faces, dtype=np.int64)
    uniq, inverse = np.unique(verts, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[faces]
    keep = (
        (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    )
    faces = faces[keep]
    tri = uniq[faces]
    if np.einsum("ij,ij->i", tri[:, 0], np.cross(tri[:, 1], tri[:, 2])).sum() < 0:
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


def build_heightfields(scene: Scene) -> dict[int, Heightfield]:
    """Heightfield of every heightmap obstacle, keyed by obstacle position."""
    zmin = scene.bounds.lifted().lo[2]
    return {
        k: _hf_reindexed(heightfield_of(obs, zmin), k)
        for k, obs in enumerate(scene.obstacles)
        if isinstance(obs, HeightmapObstacle)
    }


def _hf_reindexed(hf: Heightfield, k: int) -> Heightfield:
    if hf.solid == k:
        return hf
    return Heightfield(
        solid=k,
        x0=hf.x0,
        y0=hf.y0,
        dx=hf.dx,
        dy=hf.dy,
        heights=hf.heights,
        cell_min=hf.cell_min,
        cell_max=hf.cell_max,
        zbot=hf.zbot,
    )


def _reindexed(s: Solid, k: int) -> Solid:
    pieces = tuple(ConvexPiece(vertices=p.vertices, planes=p.planes, solid=k) for p in s.pieces)
    return Solid(
        index=k,
        kind=s.kind,
        vertices=s.vertices,
        faces=s.faces,
        pieces=pieces,
        exact_pieces=s.exact_pieces,
        lo=s.lo,
        hi=s.hi,
    )
