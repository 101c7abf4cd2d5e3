"""Terrain: a heightmap obstacle as a grid surface, a closed solid and exact convex prisms.

``heights[j][i]`` is the surface height at ``x = min_x + i*dx``, ``y = min_y + j*dy``; each grid
square is split along its (i, j)-(i+1, j+1) diagonal. The solid is everything below the surface
over the footprint, down to the bottom ``zbot = min(world min z, min height) - 1`` (one metre
under the world, so no prism is ever flat; inside the world this is exactly "down to the world's
min z"). Closed surface: top grid, four side skirts, a bottom fan. Pieces: one triangular prism
per top triangle (top triangle down to ``zbot``), exact; :func:`terrain_prisms` finds the few
prisms a segment may meet by walking the grid.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planner.core.geometry import Box, Solid
from planner.core.model import HeightmapObstacle, Scene
from planner.core.pieces import PieceArray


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
        footprint): the terrain column ``[lo, hi] x [zbot, min_under]`` lies inside the solid.
        """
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


def _prisms(tris: np.ndarray, zb: float, solid: int) -> PieceArray:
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
    return PieceArray(verts, planes, solid)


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


def terrain_prisms(hf: Heightfield, p: np.ndarray, q: np.ndarray, *, pad: float) -> np.ndarray:
    """Indices of the terrain prisms (2 per grid square, row-major, lower triangle first) that
    p->q may come within ``pad`` of: squares its xy projection crosses (grown by pad) where the
    segment's lowest z over the square is at most the square's max height + pad.
    """
    lo, hi = np.minimum(p, q) - pad, np.maximum(p, q) + pad
    sl = hf.cells_overlapping(lo, hi)
    if sl is None or lo[2] > hf.cell_max[sl].max():
        return np.zeros(0, dtype=np.int64)
    jj, ii = np.mgrid[sl[0], sl[1]]
    jj, ii = jj.ravel(), ii.ravel()
    d = q - p
    t0, t1 = np.zeros(len(ii)), np.ones(len(ii))
    for axis, k, step, origin in ((0, ii, hf.dx, hf.x0), (1, jj, hf.dy, hf.y0)):
        a = origin + k * step - pad
        b = origin + (k + 1) * step + pad
        if d[axis] != 0:
            ta, tb = (a - p[axis]) / d[axis], (b - p[axis]) / d[axis]
            t0 = np.maximum(t0, np.minimum(ta, tb))
            t1 = np.minimum(t1, np.maximum(ta, tb))
        else:
            out = (p[axis] < a) | (p[axis] > b)
            t1 = np.where(out, -1.0, t1)
    zlow = np.minimum(p[2] + t0 * d[2], p[2] + t1 * d[2])
    keep = (t0 <= t1) & (zlow <= hf.cell_max[jj, ii] + pad)
    sq = jj[keep] * (hf.nx - 1) + ii[keep]
    return np.stack([2 * sq, 2 * sq + 1], axis=1).ravel()
