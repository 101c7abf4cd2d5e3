"""Value types shared by the geometry stages: axis-aligned boxes, convex pieces, solids.

2D worlds are embedded in 3D for every geometric query: a 2D point (x, y) becomes
(x, y, 0.5), a 2D box [lo, hi] becomes lo×[0, 1] .. hi×[0, 1] (``Z2D_CELL``), and a 2D
obstacle is extruded over ``Z2D_OBSTACLE`` (strictly wider), so a 3D segment between lifted
boxes meets a lifted obstacle iff its 2D projection meets the 2D obstacle.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from itertools import product

import numpy as np

Z2D_CELL = (0.0, 1.0)
Z2D_OBSTACLE = (-1.0, 2.0)


@dataclass(frozen=True, slots=True)
class Box:
    """Closed axis-aligned box in scene dimensions (2 or 3). ``lo`` and ``hi`` are float tuples.

    A point is the degenerate box ``lo == hi``.
    """

    lo: tuple[float, ...]
    hi: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.lo) != len(self.hi) or len(self.lo) not in (2, 3):
            raise ValueError(f"box corners must both have 2 or 3 coordinates, got {self.lo}, {self.hi}")
        if any(a > b for a, b in zip(self.lo, self.hi)):
            raise ValueError(f"box min must not exceed max, got {self.lo}, {self.hi}")

    @classmethod
    def of(cls, lo, hi) -> Box:
        return cls(tuple(float(v) for v in lo), tuple(float(v) for v in hi))

    @classmethod
    def point(cls, p) -> Box:
        t = tuple(float(v) for v in p)
        return cls(t, t)

    @property
    def dims(self) -> int:
        return len(self.lo)

    @property
    def lo_arr(self) -> np.ndarray:
        return np.asarray(self.lo, dtype=np.float64)

    @property
    def hi_arr(self) -> np.ndarray:
        return np.asarray(self.hi, dtype=np.float64)

    @property
    def center(self) -> np.ndarray:
        return (self.lo_arr + self.hi_arr) / 2.0

    @property
    def size(self) -> np.ndarray:
        return self.hi_arr - self.lo_arr

    def corners(self) -> np.ndarray:
        """(2**dims, dims) float64 corner points."""
        return np.array(list(product(*zip(self.lo, self.hi))), dtype=np.float64)

    def contains_point(self, p, *, tol: float = 0.0) -> bool:
        p = np.asarray(p, dtype=np.float64)
        return bool(np.all(p >= self.lo_arr - tol) and np.all(p <= self.hi_arr + tol))

    def contains_box(self, other: Box) -> bool:
        return all(a <= c and d <= b for a, b, c, d in zip(self.lo, self.hi, other.lo, other.hi))

    def intersects(self, other: Box) -> bool:
        """Closed intersection (touching counts)."""
        return all(c <= b and a <= d for a, b, c, d in zip(self.lo, self.hi, other.lo, other.hi))

    def overlaps_interior(self, other: Box) -> bool:
        """Open intersection: the interiors meet."""
        return all(c < b and a < d for a, b, c, d in zip(self.lo, self.hi, other.lo, other.hi))

    def grown(self, r: float) -> Box:
        return Box(tuple(v - r for v in self.lo), tuple(v + r for v in self.hi))

    def split(self) -> list[Box]:
        """The 2**dims children of an octree (quadtree) split at the midpoint."""
        mid = tuple((a + b) / 2.0 for a, b in zip(self.lo, self.hi))
        out = []
        for choice in product((0, 1), repeat=self.dims):
            lo = tuple(self.lo[i] if c == 0 else mid[i] for i, c in enumerate(choice))
            hi = tuple(mid[i] if c == 0 else self.hi[i] for i, c in enumerate(choice))
            out.append(Box(lo, hi))
        return out

    def shared_face(self, other: Box) -> Box | None:
        """The common face if the boxes touch along a face of positive (d-1)-area, else None."""
        touching_axis = -1
        lo, hi = [], []
        for i, (a, b, c, d) in enumerate(zip(self.lo, self.hi, other.lo, other.hi)):
            if b == c or d == a:
                if touching_axis >= 0 or (b == c and d == a):
                    return None
                touching_axis = i
                v = b if b == c else a
                lo.append(v)
                hi.append(v)
            else:
                low, high = max(a, c), min(b, d)
                if low >= high:
                    return None
                lo.append(low)
                hi.append(high)
        if touching_axis < 0:
            return None
        return Box(tuple(lo), tuple(hi))

    def lifted(self, *, obstacle: bool = False) -> Box:
        """This box in 3D (identity for 3D boxes); see the module docstring."""
        if self.dims == 3:
            return self
        z0, z1 = Z2D_OBSTACLE if obstacle else Z2D_CELL
        return Box((*self.lo, z0), (*self.hi, z1))

    def to_json(self) -> dict:
        return {"min": [_num(v) for v in self.lo], "max": [_num(v) for v in self.hi]}


def _num(v: float) -> float | int:
    return int(v) if float(v).is_integer() else float(v)


def lift_points(points: np.ndarray) -> np.ndarray:
    """(n, 2|3) -> (n, 3) float64; 2D points get z = mid of ``Z2D_CELL``."""
    pts = np.asarray(points, dtype=np.float64)
    if pts.shape[-1] == 3:
        return pts
    z = np.full(pts.shape[:-1] + (1,), (Z2D_CELL[0] + Z2D_CELL[1]) / 2.0)
    return np.concatenate([pts, z], axis=-1)


@dataclass(frozen=True, slots=True, kw_only=True)
class ConvexPiece:
    """A closed convex polytope in 3D.

    Attributes:
        vertices: (n, 3) float64 vertices.
        planes: (k, 4) float64 rows (nx, ny, nz, d) with unit outward normals; the piece is
            ``{x : n·x <= d for every row}``.
        solid: index of the solid this piece belongs to.
    """

    vertices: np.ndarray
    planes: np.ndarray
    solid: int = 0


@dataclass(frozen=True, slots=True, kw_only=True)
class Solid:
    """One obstacle as closed 3D geometry.

    Attributes:
        index: position in the scene's ``obstacles`` list.
        kind: ``box``, ``heightmap``, ``mesh`` or ``turbine``.
        vertices: (n, 3) float64 surface vertices.
        faces: (m, 3) int64 triangles, outward-oriented. The triangles form one or more closed
            components (shared vertex indices within a component); the solid is the union of
            the regions they enclose.
        pieces: convex pieces; when ``exact_pieces`` their union equals the solid exactly,
            otherwise (meshes) it is empty or a subset.
        exact_pieces: see ``pieces``.
        lo, hi: (3,) float64 axis-aligned bounds.
        surface: an open mesh (``closed = false``): the obstacle is the union of its closed
            triangles, thin opaque surfaces with no inside; ``faces`` need not be closed or
            oriented, ``pieces`` is empty.
    """

    index: int
    kind: str
    vertices: np.ndarray
    faces: np.ndarray
    pieces: Sequence[ConvexPiece] = ()  # a tuple, or a PieceArray (terrain prisms)
    exact_pieces: bool = False
    lo: np.ndarray = field(default_factory=lambda: np.zeros(3))
    hi: np.ndarray = field(default_factory=lambda: np.zeros(3))
    surface: bool = False

    @property
    def name(self) -> str:
        return f"obstacle {self.index}"
