"""Run-time values of the spec atoms from drone positions (one evaluation per control tick).

| atom | True | False | None (neither) |
|---|---|---|---|
| ``visible(x, R)`` | proven FULL: ``world.hull_free`` of the point (or of a small box around it) and R | every sampled ray x -> R exactly blocked | otherwise, e.g. a free and a blocked segment are known |
| ``visible(x, y)`` | the segment between the drones is free (exact) | it is blocked (exact) | never |
| ``in(x, R)`` | inside R by more than ``BOUNDARY_TOL`` | outside R by more than it | on the boundary |

The ``monitor_rays`` sampled rays for ``visible(x, R)`` go to the 8 corners of R (4 in 2D)
inset by ``INSET`` times R's size, plus uniformly random points of R from a seeded
``np.random.Generator`` (fresh points at every full evaluation). Every ray is decided by the
exact float64 segment test (``World.segments_blocked_exact``, equal to ``World.segment_blocked``
row by row and 30-40x faster; in scenes with meshes the embree cast ``World.segments_blocked``
goes first and only its hits are confirmed). True is always proven; False is a sampled judgement,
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

from envs.kernels import in_boxes
from envs.proof_boxes import FREE_BOX, ProofBoxes
from planner.core.errors import InputError
from planner.core.geometry import Box
from planner.ltl.ast import Atom
from planner.scene import Scene
from planner.world import World
from planner.world.segments import PlaneSet

BOUNDARY_TOL = 1e-9
INSET = 1e-3
SMALL_PIECE = 8.0  # m, pieces at most this wide in x are found through the sorted index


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
    if (q > lo + tol).all() and (q < hi - tol).all():
        return True
    if (q < lo - tol).any() or (q > hi + tol).any():
        return False
    return None


class AtomMonitor(ProofBoxes):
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
        self._robot_names = [r.name for r in scene.robots]
        self._robot_rows = np.array(
            [self._robot_names.index(a.a) for a in self.atoms if a.a in robots], dtype=np.int64
        )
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
        self._lifted_corners: dict[Box, np.ndarray] = {}
        # the convex pieces (``world.pieces``) that may prove a region hidden
        self._pieces = PlaneSet.of_pieces(world.pieces)
        self._has_meshes = any(not s.exact_pieces for s in world.solids)
        self.rng = np.random.default_rng(seed)
        self._memo: dict[tuple[str, str], dict] = {}
        n = len(self.atoms)  # per atom: the box of a remembered whole-box proof, its value
        self._box_lo, self._box_hi = np.full((n, self.dims), np.nan), np.full((n, self.dims), np.nan)
        self._box_value: list[bool | None] = [None] * n
        self._box_dict: dict[str, bool | None] | None = None  # the values keyed, made once
        self._team_lo = self._team_hi = self._box_lo  # per robot: see _team_boxes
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
        self._memo = {}
        self._box_lo[:], self._box_hi[:] = np.nan, np.nan
        self._team_boxes()

    def mentions(self, agent: str) -> tuple[int, ...]:
        """Indices (into ``atoms``) of the atoms naming ``agent``."""
        return tuple(
            i
            for i, a in enumerate(self.atoms)
            if a.a == agent or (a.pred == "visible" and a.b == agent)
        )

    def evaluate(self, positions: Mapping[str, np.ndarray]) -> dict[str, bool | None]:
        """Values of every atom, keyed by canonical text.

        Atoms whose drone is still inside the box of its remembered proof (hidden, free, or
        a PARTIAL witness pair) keep their value (one containment test for all of them);
        the other remembered proofs are re-checked in two batched exact tests; the atoms
        whose proof fails are evaluated afresh, in atom order.

        Args:
            positions: robot -> (dims,) float64 position in scene dimensions.
        """
        at = {r: np.asarray(q, dtype=np.float64) for r, q in positions.items()}
        here = np.array([at[a.a] for a in self.atoms]).reshape(len(self.atoms), self.dims)
        return self._evaluate(here, at)

    def evaluate_team(self, team: np.ndarray) -> dict[str, bool | None]:
        """:meth:`evaluate` with every scene robot's position as row i of (robots, dims)
        ``team``, in scene robot order.
        """
        lo = self._team_lo
        if team.shape == lo.shape and in_boxes(team, lo, self._team_hi, self._true, self._inside):
            got = self._box_dict  # every atom in its proof box: their values (a fresh dict)
            if got is None:
                got = self._box_dict = self._values(self._box_value)
            return got.copy()
        return self._evaluate(team[self._robot_rows], dict(zip(self._robot_names, team)))

    def _team_boxes(self) -> None:
        """Per robot the intersection of its atoms' proof boxes (a robot without atoms:
        everywhere; an atom without a box: NaN), so that one containment test of the team
        finds whether every atom is in its box.
        """
        n = len(self._robot_names)
        lo, hi = np.full((n, self.dims), -np.inf), np.full((n, self.dims), np.inf)
        np.maximum.at(lo, self._robot_rows, self._box_lo)  # NaN propagates
        np.minimum.at(hi, self._robot_rows, self._box_hi)
        self._team_lo, self._team_hi = lo, hi
        self._true, self._inside = np.ones(n, dtype=bool), np.empty(n, dtype=bool)

    def _values(self, vals: list[bool | None]) -> dict[str, bool | None]:
        """The values keyed by atom text."""
        return dict(zip(self.texts, vals))

    def _evaluate(self, here: np.ndarray, at: Mapping[str, np.ndarray]) -> dict[str, bool | None]:
        """Values from ``here`` (atom i's robot position in row i) and ``at`` (robot ->
        position).
        """
        inside = np.asarray(((here >= self._box_lo) & (here <= self._box_hi)).all(axis=1))
        if inside.all():
            return self._values(self._box_value)
        vals = list(self._box_value)
        rest = (~inside).nonzero()[0].tolist()
        out: dict[str, bool | None] = {}
        self._check(rest, at, out)
        for i in rest:
            vals[i] = out[self.texts[i]]
            self._remember_box(i)
        self._team_boxes()
        return self._values(vals)

    def _remember_box(self, i: int) -> None:
        """Refresh atom i's proof box from its memo (none unless a box proof holds)."""
        atom = self.atoms[i]
        memo = self._memo.get((atom.a, atom.b), {}) if atom.pred == "visible" else {}
        box, value = None, None
        for kind, key, proved in _BOX_PROOFS:
            if kind in memo:
                box, value = memo.get(key), proved
                break
        if box is None:
            self._box_lo[i], self._box_hi[i] = np.nan, np.nan
        else:
            self._box_lo[i], self._box_hi[i] = box
        self._box_value[i] = value
        self._box_dict = None

    def _check(
        self, rest: list[int], at: Mapping[str, np.ndarray], out: dict[str, bool | None]
    ) -> None:
        """Values of atoms ``rest`` (indices, in atom order; none inside its proof box)."""
        pairs, occl, wit, todo = [], [], [], []
        for i in rest:
            atom, text = self.atoms[i], self.texts[i]
            p = at[atom.a]
            if atom.pred == "in":
                out[text] = in_region(p, self._regions[atom.b])
                continue
            if atom.b not in self._regions:
                pairs.append((text, p, at[atom.b]))
                continue
            memo = self._memo.setdefault((atom.a, atom.b), {})
            job = (text, p, self._regions[atom.b], memo)
            if "occluder" in memo:
                occl.append(job)
            elif "witness" in memo:
                wit.append(job)
            else:
                todo.append(job)
        if pairs:
            hit = self.world.segments_blocked_exact(
                np.array([a for _, a, _ in pairs]), np.array([b for *_, b in pairs])
            )
            for (text, *_), h in zip(pairs, hit):
                out[text] = not h
        if occl:  # the remembered piece still blocks the segments to all 8 corners: hidden
            ok = self._occluders_block(
                [j[1] for j in occl], [j[2] for j in occl], [j[3]["occluder"] for j in occl]
            )
            for job, good in zip(occl, ok):
                if good:
                    out[job[0]] = False
                    self._hidden_box(*job[1:])
                else:
                    todo.append(job)
        if wit:  # the free witness is still free and the blocked one blocked: PARTIAL
            P = np.array([j[1] for j in wit for _ in range(2)])
            Q = np.array([q for j in wit for q in j[3]["witness"]])
            got = self.world.segments_blocked_exact(P, Q).reshape(-1, 2)
            for job, (f, b) in zip(wit, got):
                if not f and b:
                    out[job[0]] = None
                    if not _within(job[1].tolist(), job[3].get("witness_tried")):
                        self._witness_box(job[1], job[3])
                else:
                    todo.append(job)
        todo.sort(key=lambda j: self._rank[j[0]])
        for text, p, box, memo in todo:
            was_free = "free_box" in memo
            memo.clear()
            out[text] = self._evaluate_region(p, box, memo, hull_first=was_free)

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

    def _evaluate_region(
        self, p: np.ndarray, box: Box, memo: dict, *, hull_first: bool = False
    ) -> bool | None:
        """Evaluate afresh, remembering the proof in ``memo``; ``hull_first`` (the drone just
        left a free box) tries the free-box hull before the rays: when it is free every ray
        is (they lie in it), so the value is the one the rays would lead to, and the rays
        are still drawn, so the sampler's stream does not change.
        """
        targets = self.sample_targets_box(box)
        grown = Box.of(p - FREE_BOX, p + FREE_BOX)
        if hull_first and self.world.hull_free(grown, box):
            memo["free_box"] = (grown.lo_arr.tolist(), grown.hi_arr.tolist())
            return True
        starts = np.repeat(p[None, :], len(targets), axis=0)
        if self._has_meshes:  # fast float32 guess first, exact confirmation after
            blocked = np.asarray(self.world.segments_blocked(starts, targets), dtype=bool)
            idx = np.flatnonzero(blocked)
            blocked[idx] = self.world.segments_blocked_exact(starts[idx], targets[idx])
        else:
            blocked = self.world.segments_blocked_exact(starts, targets)
        if blocked.all():
            piece = self._find_occluder(p, box)
            if piece is not None:
                memo["occluder"] = piece
            return False
        if blocked.any():
            free = targets[np.flatnonzero(~blocked)[0]]
            memo["witness"] = (free, targets[np.flatnonzero(blocked)[0]])
            return None
        if not hull_first and self.world.hull_free(grown, box):
            memo["free_box"] = (grown.lo_arr.tolist(), grown.hi_arr.tolist())
            return True
        return True if self.world.hull_free(Box.point(p), box) else None


# memo key of a proof, key of its box, the value it proves (checked in this order)
_BOX_PROOFS = (("occluder", "hidden_box", False), ("free_box", "free_box", True),
               ("witness", "witness_box", None))


def _within(p: list[float], box: tuple[list[float], list[float]] | None) -> bool:
    """Whether point p lies in the closed box ``(lo, hi)`` (False when there is none)."""
    return box is not None and all(lo <= v <= hi for v, lo, hi in zip(p, *box))
