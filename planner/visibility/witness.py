"""PARTIAL witnesses: candidate segments by fast batched casting, then float64 verification.

Sampling only *finds* candidates; a witness counts once ``World.verify_free`` (distance above the
margin from every obstacle, endpoints outside every solid) or ``World.verify_blocked`` (the
segment enters an obstacle's interior by more than the margin) has proven it, and its endpoints
lie in the boxes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linprog

from planner.core.geometry import Box
from planner.visibility import occluders
from planner.visibility.context import Context
from planner.visibility.geom import Shaft, lift_box
from planner.visibility.labels import Segment
from planner.world import World

# a segment as two points: a Segment, or a pair of (d,) arrays
SegmentLike = tuple[Sequence[float] | np.ndarray, Sequence[float] | np.ndarray]

MARGIN = 1e-6  # verification margin, metres
INSET = 0.01  # corner samples sit this fraction of the box size inside the box
TRIES = 8  # candidates verified per kind before giving up


@dataclass(slots=True)
class Samples:
    """Cast candidate segments: (n, d) endpoints in scene dimensions and the fast guess."""

    p: np.ndarray
    q: np.ndarray
    blocked: np.ndarray

    @property
    def any_free(self) -> bool:
        return bool((~self.blocked).any())

    @property
    def any_blocked(self) -> bool:
        return bool(self.blocked.any())


def in_box(box: Box, pts: np.ndarray) -> np.ndarray:
    """(n, d) points sampled inside the box for unit-cube coordinates ``pts``."""
    return box.lo_arr + pts * box.size


def corner_pairs(a: Box, b: Box, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """All corner-to-corner pairs (4**d), inset and jittered so they avoid the boxes' faces."""
    d = a.dims
    cube = np.array([[(i >> k) & 1 for k in range(d)] for i in range(2**d)], dtype=np.float64)

    def jittered(n: int) -> np.ndarray:
        u = INSET + rng.random((n, d)) * INSET
        return np.abs(np.tile(cube, (n // len(cube), 1)) - u)

    pa = in_box(a, jittered(2**d))
    pb = in_box(b, jittered(2**d))
    return np.repeat(pa, len(pb), axis=0), np.tile(pb, (len(pa), 1))


def random_pairs(
    a: Box, b: Box, rng: np.random.Generator, *, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """``n`` random segment endpoints (p in a, q in b), inset from the faces: (n, d) each."""
    u = INSET + (1 - 2 * INSET) * rng.random((n, a.dims))
    w = INSET + (1 - 2 * INSET) * rng.random((n, b.dims))
    return in_box(a, u), in_box(b, w)


def search(
    world, a: Box, b: Box, *, rng: np.random.Generator, n_random: int = 1024, n_more: int = 3072
) -> tuple[Samples, int]:
    """Corner pairs then ``n_random`` random pairs, cast in one batch; if every candidate reads
    blocked, ``n_more`` further random pairs. Returns the samples and the number of batches.
    """
    pc, qc = corner_pairs(a, b, rng)
    pr, qr = random_pairs(a, b, rng, n=n_random)
    p, q = np.concatenate([pc, pr]), np.concatenate([qc, qr])
    blocked = np.asarray(world.segments_blocked(p, q), dtype=bool)
    batches = 1
    if n_more and blocked.all():
        p2, q2 = random_pairs(a, b, rng, n=n_more)
        b2 = np.asarray(world.segments_blocked(p2, q2), dtype=bool)
        p, q, blocked = (
            np.concatenate([p, p2]),
            np.concatenate([q, q2]),
            np.concatenate([blocked, b2]),
        )
        batches += 1
    return Samples(p=p, q=q, blocked=blocked), batches


def extend(
    world: World, a: Box, b: Box, *, rng: np.random.Generator, samples: Samples, n: int
) -> Samples:
    """The samples plus ``n`` more random pairs, cast in one batch."""
    p, q = random_pairs(a, b, rng, n=n)
    blocked = np.asarray(world.segments_blocked(p, q), dtype=bool)
    return Samples(
        p=np.concatenate([samples.p, p]),
        q=np.concatenate([samples.q, q]),
        blocked=np.concatenate([samples.blocked, blocked]),
    )


def _seg(p: np.ndarray, q: np.ndarray) -> Segment:
    return (tuple(float(v) for v in p), tuple(float(v) for v in q))


def verify_free_segment(
    world: World, a: Box, b: Box, *, seg: SegmentLike, tol: float = 1e-9
) -> bool:
    """Proof that ``seg`` = (p, q) is a free segment from a to b (endpoints in the boxes,
    outside solids).
    """
    p, q = (np.asarray(v, dtype=np.float64) for v in seg)
    if not (a.contains_point(p, tol=tol) and b.contains_point(q, tol=tol)):
        return False
    if np.asarray(world.contains(np.stack([p, q]))).any():
        return False
    return bool(world.verify_free(p, q, margin=MARGIN))


def verify_blocked_segment(
    world: World, a: Box, b: Box, *, seg: SegmentLike, tol: float = 1e-9
) -> bool:
    """Proof that ``seg`` = (p, q) is a blocked segment from a to b."""
    p, q = (np.asarray(v, dtype=np.float64) for v in seg)
    if not (a.contains_point(p, tol=tol) and b.contains_point(q, tol=tol)):
        return False
    return bool(world.verify_blocked(p, q, margin=MARGIN))


def _order(idx: np.ndarray, s: Samples, *, a: Box, b: Box) -> np.ndarray:
    """Candidates most central first (far from the box faces: robust to verify)."""
    if len(idx) <= TRIES:
        return idx
    ua = np.abs((s.p[idx] - a.center) / np.maximum(a.size, 1e-12)).max(axis=1)
    ub = np.abs((s.q[idx] - b.center) / np.maximum(b.size, 1e-12)).max(axis=1)
    return idx[np.argsort(ua + ub, kind="stable")]


def verified_free(world, a: Box, b: Box, *, s: Samples) -> tuple[Segment | None, int]:
    """First verified free segment among the candidates read free (at most TRIES tried)."""
    tests = 0
    for i in _order(np.flatnonzero(~s.blocked), s, a=a, b=b)[:TRIES]:
        tests += 1
        if verify_free_segment(world, a, b, seg=(s.p[i], s.q[i])):
            return _seg(s.p[i], s.q[i]), tests
    return None, tests


def verified_blocked(world, a: Box, b: Box, *, s: Samples) -> tuple[Segment | None, int]:
    """First verified blocked segment among the candidates read blocked (at most TRIES tried)."""
    tests = 0
    for i in _order(np.flatnonzero(s.blocked), s, a=a, b=b)[:TRIES]:
        tests += 1
        if verify_blocked_segment(world, a, b, seg=(s.p[i], s.q[i])):
            return _seg(s.p[i], s.q[i]), tests
    return None, tests


def find_blocked(
    ctx: Context, a: Box, b: Box, *, rng: np.random.Generator, n: int = 256
) -> tuple[Segment | None, int]:
    """A verified blocked segment: the centre segment, else cast samples, else a segment aimed
    at a convex piece in the shaft (:func:`blocked_through_pieces`).
    """
    world = ctx.world
    c = _seg(a.center, b.center)
    if verify_blocked_segment(world, a, b, seg=c):
        return c, 1
    s, batches = search(world, a, b, rng=rng, n_random=n, n_more=0)
    seg, t = verified_blocked(world, a, b, s=s)
    tests = 1 + batches + t
    if seg is None:
        seg, t = blocked_through_pieces(ctx, a, b, sh=Shaft(*lift_box(a), *lift_box(b)))
        tests += t
    return seg, tests


def blocked_through_pieces(
    ctx: Context, a: Box, b: Box, *, sh: Shaft, max_lp: int = 24
) -> tuple[Segment | None, int]:
    """A verified blocked segment aimed at a convex piece that meets the shaft.

    With P = (1 - t) p and Q = t q, the point x = P + Q of segment p→q (p in A, q in B) at
    parameter t is linear in (P, Q, t): one LP per piece finds the segment point deepest inside
    the piece (maximal inscribed-ball radius s). Used when sampling found no blocked segment
    although the hull is not free (e.g. a blade tip grazing the shaft).
    """
    cand = occluders.candidate_pieces(ctx, sh)
    tests = 0
    d = a.dims
    for k in cand[:max_lp]:
        planes = np.asarray(ctx.pieces[k].planes, dtype=np.float64)
        nrm = np.linalg.norm(planes[:, :3], axis=1)
        z3 = np.zeros((3, 3))
        eye = np.eye(3)
        zc = np.zeros((3, 1))
        rows = [
            np.c_[planes[:, :3], planes[:, :3], np.zeros(len(planes)), nrm],  # piece, margin s
            np.c_[eye, z3, sh.ahi[:, None], zc],  # P <= (1 - t) hiA
            np.c_[-eye, z3, -sh.alo[:, None], zc],  # P >= (1 - t) loA
            np.c_[z3, eye, -sh.bhi[:, None], zc],  # Q <= t hiB
            np.c_[z3, -eye, sh.blo[:, None], zc],  # Q >= t loB
        ]
        rhs = np.r_[planes[:, 3], sh.ahi, -sh.alo, np.zeros(3), np.zeros(3)]
        tests += 1
        res = linprog(
            np.r_[np.zeros(7), -1.0],
            A_ub=np.concatenate(rows),
            b_ub=rhs,
            bounds=[(None, None)] * 6 + [(0.01, 0.99), (None, 1.0)],
            method="highs",
        )
        if res.status != 0 or -res.fun <= 4 * MARGIN:
            continue
        t = res.x[6]
        p = np.clip(res.x[:3] / (1 - t), sh.alo, sh.ahi)[:d]
        q = np.clip(res.x[3:6] / t, sh.blo, sh.bhi)[:d]
        tests += 1
        if verify_blocked_segment(ctx.world, a, b, seg=(p, q)):
            return _seg(p, q), tests
    return None, tests
