"""Run-time values of the spec atoms from drone positions (one evaluation per control tick).

| atom | True | False | None (neither) |
|---|---|---|---|
| ``visible(x, R)`` | proven FULL: ``world.hull_free`` of the point (or of a small box around it) and R | every sampled ray x -> R exactly blocked | otherwise, e.g. a free and a blocked segment are known |
| ``visible(x, y)`` | the segment between the drones is free (exact) | it is blocked (exact) | never |
| ``in(x, R)`` | inside R by more than ``BOUNDARY_TOL`` | outside R by more than it | on the boundary |

The ``monitor_rays`` sampled rays for ``visible(x, R)`` go to the 8 corners of R (4 in 2D)
inset by ``INSET`` times R's size, plus uniformly random points of R from a seeded
``np.random.Generator`` (fresh points at every full evaluation). Every ray is decided by the
exact float64 segment test (:class:`ExactSegments`, equal to ``World.segment_blocked`` row by
row and 30-40x faster; in scenes with meshes the embree cast ``World.segments_blocked`` goes
first and only its hits are confirmed). True is always proven; False is a sampled judgement,
proven when one convex obstacle piece blocks the segments to R's 8 corners (the points c
whose segment x -> c meets a convex set form a convex set, so the corners decide).

Proofs are remembered per (robot, region) and re-checked exactly at the next position before
use: the blocking piece (8 segment tests), the free box (a containment test), or a free and
a blocked witness segment (2 tests, a proven PARTIAL reads None). Only when the remembered
proof fails is the full evaluation run again.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from planner.core.errors import InputError
from planner.core.geometry import Box, lift_points
from planner.ltl.ast import Atom
from planner.scene import Scene
from planner.world import World

BOUNDARY_TOL = 1e-9
INSET = 1e-3
SMALL_PIECE = 8.0  # m, pieces at most this wide in x are found through the sorted index
FREE_BOX = 0.15  # m, half-size of the box around a drone whose hull to R is tried first


def atom_text(atom: Atom) -> str:
    """Canonical text, e.g. ``visible(x,R)``."""
    return str(atom)


def encode_value(value: bool | None) -> float:
    """1.0 true, 0.0 false, 0.5 neither."""
    if value is None:
        return 0.5
    return 1.0 if value else 0.0


def in_region(point, box: Box, *, tol: float = BOUNDARY_TOL) -> bool | None:
    """Three-valued containment of a point (scene dimensions) in a closed box."""
    q = np.asarray(point, dtype=np.float64)
    lo, hi = box.lo_arr, box.hi_arr
    if np.all(q > lo + tol) and np.all(q < hi - tol):
        return True
    if np.any(q < lo - tol) or np.any(q > hi + tol):
        return False
    return None


class AtomMonitor:
    """Evaluates a fixed set of atoms against a world.

    Args:
        world: the scene's ``planner.world.World``.
        atoms: atoms of the spec (robots and regions must exist in the scene).
        rays: sampled rays per ``visible(x, R)`` evaluation (at least the corner count).
        seed: seed of the ray sampler.

    Raises:
        InputError: an atom names an unknown robot or region, or ``rays`` is too small.
    """

    def __init__(self, world: World, atoms: Iterable[Atom], *, rays: int = 64, seed: int = 0):
        scene: Scene = world.scene
        self.world = world
        self.dims = scene.dimensions
        self.atoms: tuple[Atom, ...] = tuple(sorted(atoms, key=atom_text))
        self.texts = tuple(atom_text(a) for a in self.atoms)
        self._rank = {t: i for i, t in enumerate(self.texts)}
        corners = 2**self.dims
        if int(rays) < corners:
            raise InputError(
                f"must be at least {corners} (the region corners), got {rays}", field="monitor_rays"
            )
        self.rays = int(rays)
        robots = {r.name for r in scene.robots}
        regions = {r.name: r.box for r in scene.regions}
        self._regions = regions
        for atom in self.atoms:
            if atom.a not in robots:
                raise InputError(
                    f"{atom_text(atom)}: {atom.a!r} is not a robot of the scene",
                    file=scene.path,
                    field="spec.formula",
                )
            if atom.pred == "in" and atom.b not in regions:
                raise InputError(
                    f"{atom_text(atom)}: {atom.b!r} is not a region of the scene",
                    file=scene.path,
                    field="spec.formula",
                )
            if atom.pred == "visible" and atom.b not in regions and atom.b not in robots:
                raise InputError(
                    f"{atom_text(atom)}: {atom.b!r} is neither a robot nor a region",
                    file=scene.path,
                    field="spec.formula",
                )
        self._corners = {box: self._inset_corners(box) for box in regions.values()}
        self.exact = ExactSegments(world)
        self.reset(seed)

    def _inset(self, box: Box) -> np.ndarray:
        c = self._corners.get(box)
        if c is None:
            c = self._corners[box] = self._inset_corners(box)
        return c

    @staticmethod
    def _inset_corners(box: Box) -> np.ndarray:
        lo, hi = box.lo_arr, box.hi_arr
        margin = (hi - lo) * INSET
        return Box.of(lo + margin, hi - margin).corners()

    def reset(self, seed: int) -> None:
        """Restart the ray sampler from ``seed`` and forget remembered proofs."""
        self.rng = np.random.default_rng(seed)
        self._memo: dict[tuple[str, str], dict] = {}

    def mentions(self, agent: str) -> tuple[int, ...]:
        """Indices (into ``atoms``) of the atoms naming ``agent``."""
        return tuple(
            i
            for i, a in enumerate(self.atoms)
            if a.a == agent or (a.pred == "visible" and a.b == agent)
        )

    def evaluate(self, positions: Mapping[str, np.ndarray]) -> dict[str, bool | None]:
        """Values of every atom, keyed by canonical text.

        Remembered proofs of all ``visible(x, R)`` atoms are re-checked in two batched exact
        tests; the atoms whose proof fails are evaluated afresh, in atom order.

        Args:
            positions: robot -> (dims,) float64 position in scene dimensions.
        """
        out: dict[str, bool | None] = {}
        pairs, occl, wit, todo = [], [], [], []
        for atom, text in zip(self.atoms, self.texts):
            p = np.asarray(positions[atom.a], dtype=np.float64)
            if atom.pred == "in":
                out[text] = in_region(p, self._regions[atom.b])
                continue
            if atom.b not in self._regions:
                pairs.append((text, p, np.asarray(positions[atom.b], dtype=np.float64)))
                continue
            memo = self._memo.setdefault((atom.a, atom.b), {})
            job = (text, p, self._regions[atom.b], memo)
            if "occluder" in memo:
                occl.append(job)
            elif "free_box" in memo:
                lo, hi = memo["free_box"]
                if np.all(p >= lo) and np.all(p <= hi):
                    out[text] = True  # conv(B u R) free, p in B: proven FULL
                else:
                    todo.append(job)
            elif "witness" in memo:
                wit.append(job)
            else:
                todo.append(job)
        if pairs:
            hit = self.exact.blocked(
                np.array([a for _, a, _ in pairs]), np.array([b for *_, b in pairs])
            )
            for (text, *_), h in zip(pairs, hit):
                out[text] = not h
        if occl:  # the remembered piece still blocks the segments to all 8 corners: hidden
            ok = self.exact.occluders_block(
                [j[1] for j in occl], [j[2] for j in occl], [j[3]["occluder"] for j in occl]
            )
            for job, good in zip(occl, ok):
                if good:
                    out[job[0]] = False
                else:
                    todo.append(job)
        if wit:  # the free witness is still free and the blocked one blocked: PARTIAL
            P = np.array([j[1] for j in wit for _ in range(2)])
            Q = np.array([q for j in wit for q in j[3]["witness"]])
            got = self.exact.blocked(P, Q).reshape(-1, 2)
            for job, (f, b) in zip(wit, got):
                if not f and b:
                    out[job[0]] = None
                else:
                    todo.append(job)
        todo.sort(key=lambda j: self._rank[j[0]])
        for text, p, box, memo in todo:
            memo.clear()
            out[text] = self._evaluate_region(p, box, memo)
        return {t: out[t] for t in self.texts}

    def sample_targets(self, region: str) -> np.ndarray:
        """(rays, dims) float64: inset corners of the region, then random points in it."""
        return self.sample_targets_box(self._regions[region])

    def sample_targets_box(self, box: Box) -> np.ndarray:
        corners = self._inset(box)
        n = self.rays - len(corners)
        rand = box.lo_arr + self.rng.random((n, self.dims)) * box.size
        return np.concatenate([corners, rand], axis=0)

    def visible_region(self, point, region: str) -> bool | None:
        """Three-valued ``visible(point, region)`` evaluated afresh (nothing remembered)."""
        return self._evaluate_region(np.asarray(point, dtype=np.float64), self._regions[region], {})

    def _evaluate_region(self, p: np.ndarray, box: Box, memo: dict) -> bool | None:
        targets = self.sample_targets_box(box)
        starts = np.repeat(p[None, :], len(targets), axis=0)
        if self.exact.has_meshes:  # fast float32 guess first, exact confirmation after
            blocked = np.asarray(self.world.segments_blocked(starts, targets), dtype=bool)
            idx = np.flatnonzero(blocked)
            blocked[idx] = self.exact.blocked(starts[idx], targets[idx])
        else:
            blocked = self.exact.blocked(starts, targets)
        if blocked.all():
            piece = self.exact.find_occluder(p, box)
            if piece is not None:
                memo["occluder"] = piece
            return False
        if blocked.any():
            free = targets[np.flatnonzero(~blocked)[0]]
            memo["witness"] = (free, targets[np.flatnonzero(blocked)[0]])
            return None
        grown = Box.of(p - FREE_BOX, p + FREE_BOX)
        if self.world.hull_free(grown, box):
            memo["free_box"] = (grown.lo_arr, grown.hi_arr)
            return True
        return True if self.world.hull_free(Box.point(p), box) else None


class ExactSegments:
    """Batched exact (float64) segment tests, equal to ``World.segment_blocked`` row by row.

    Solids with exact convex pieces are tested by a vectorised Cyrus-Beck clip of every
    segment against the pieces whose bounds it meets (closed cells: touching counts); a
    segment that misses them is passed to ``World.segment_blocked`` only when its bounds meet
    a solid without exact pieces (meshes).
    """

    def __init__(self, world: World) -> None:
        self.world = world
        exact = {s.index for s in world.solids if s.exact_pieces}
        pieces = [pc for pc in world.pieces if pc.solid in exact]
        k = max((len(pc.planes) for pc in pieces), default=1)
        planes = np.zeros((len(pieces), k, 4))
        planes[:, :, 3] = 1e300  # padding rows 0·x <= huge always hold
        for i, pc in enumerate(pieces):
            planes[i, : len(pc.planes)] = pc.planes
        self.planes = planes
        self.lo = np.array([pc.vertices.min(0) for pc in pieces]).reshape(-1, 3)
        self.hi = np.array([pc.vertices.max(0) for pc in pieces]).reshape(-1, 3)
        others = [s for s in world.solids if not s.exact_pieces]
        self.has_meshes = bool(others)
        self.other_lo = np.array([s.lo for s in others]).reshape(-1, 3)
        self.other_hi = np.array([s.hi for s in others]).reshape(-1, 3)
        self._corner_cache: dict[Box, np.ndarray] = {}
        self._index()

    def _index(self) -> None:
        """Sort the small pieces by min x so that a query scans a slab, not every piece."""
        ext = self.hi[:, 0] - self.lo[:, 0]
        small = ext <= SMALL_PIECE
        self._big = np.flatnonzero(~small)
        order = np.flatnonzero(small)[np.argsort(self.lo[small, 0], kind="stable")]
        self._order = order
        self._order_lo_x = self.lo[order, 0]

    def _near(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Indices of the pieces whose bounds meet the closed box [lo, hi] (3D), ascending."""
        i0 = np.searchsorted(self._order_lo_x, lo[0] - SMALL_PIECE, side="left")
        i1 = np.searchsorted(self._order_lo_x, hi[0], side="right")
        idx = np.concatenate([self._big, self._order[i0:i1]])
        keep = np.all(self.lo[idx] <= hi, axis=1) & np.all(self.hi[idx] >= lo, axis=1)
        return np.sort(idx[keep])

    def _corners(self, box: Box) -> np.ndarray:
        c = self._corner_cache.get(box)
        if c is None:
            c = self._corner_cache[box] = lift_points(box.corners())
        return c

    def occluders_block(self, points, boxes, pieces) -> np.ndarray:
        """(m,) bool, exact: piece ``pieces[i]`` meets the segments from ``points[i]`` to every
        corner of ``boxes[i]`` (hence every segment from the point to the box)."""
        c = [self._corners(b) for b in boxes]
        k = len(c[0])
        P = np.repeat(lift_points(np.asarray(points, dtype=np.float64)), k, axis=0)
        Q = np.concatenate(c)
        planes = np.repeat(self.planes[np.asarray(pieces, dtype=np.int64)], k, axis=0)
        return _clip_hits(P, Q, planes).reshape(-1, k).all(axis=1)

    def find_occluder(self, p: np.ndarray, box: Box) -> int | None:
        """A convex piece blocking every segment from p to ``box`` (exact), or None."""
        c = self._corners(box)
        p3 = lift_points(p[None, :])
        cand = self._near(np.minimum(p3[0], c.min(0)), np.maximum(p3[0], c.max(0)))
        if len(cand) == 0:
            return None
        m, k = len(cand), len(c)
        hits = _clip_hits(
            np.broadcast_to(p3, (m * k, 3)),
            np.tile(c, (m, 1)),
            np.repeat(self.planes[cand], k, axis=0),
        ).reshape(m, k)
        full = np.flatnonzero(hits.all(axis=1))
        return int(cand[full[0]]) if len(full) else None

    def blocked(self, P, Q) -> np.ndarray:
        """(n,) bool for segments P[i] -> Q[i] ((n, dims) arrays in scene dimensions)."""
        P3, Q3 = lift_points(np.asarray(P)), lift_points(np.asarray(Q))
        n = len(P3)
        out = np.zeros(n, dtype=bool)
        if n == 0:
            return out
        slo, shi = np.minimum(P3, Q3), np.maximum(P3, Q3)
        cand = self._near(slo.min(0), shi.max(0)) if len(self.planes) else []
        if len(cand):
            lo, hi = self.lo[cand], self.hi[cand]
            near = np.all(lo[None] <= shi[:, None], axis=2) & np.all(
                hi[None] >= slo[:, None], axis=2
            )
            si, pj = np.nonzero(near)
            pj = cand[pj]
            if len(si):
                out[np.unique(si[_clip_hits(P3[si], Q3[si], self.planes[pj])])] = True
        if len(self.other_lo):
            near = np.all(self.other_lo[None] <= shi[:, None], axis=2) & np.all(
                self.other_hi[None] >= slo[:, None], axis=2
            )
            P0, Q0 = np.asarray(P, dtype=np.float64), np.asarray(Q, dtype=np.float64)
            for i in np.flatnonzero(~out & near.any(axis=1)):
                out[i] = self.world.segment_blocked(P0[i], Q0[i])
        return out


def _clip_hits(p: np.ndarray, q: np.ndarray, planes: np.ndarray) -> np.ndarray:
    """(m,) bool: closed segment p[i]->q[i] meets closed convex cell planes[i] ((m, k, 4))."""
    d = q - p
    normals = planes[..., :3]
    num = planes[..., 3] - np.matmul(normals, p[:, :, None])[..., 0]
    den = np.matmul(normals, d[:, :, None])[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    enter = np.where(den < 0, t, -np.inf).max(axis=-1, initial=-np.inf)
    leave = np.where(den > 0, t, np.inf).min(axis=-1, initial=np.inf)
    parallel_ok = np.all((den != 0) | (num >= 0), axis=-1)
    return parallel_ok & (np.maximum(enter, 0.0) <= np.minimum(leave, 1.0))
