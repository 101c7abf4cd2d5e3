"""The ``fast`` method: hull test, witness search, cheap occlusion proofs, pair subdivision.

1. FULL iff ``World.hull_free`` (conv(A ∪ B) grown by δ misses every obstacle, containment too).
2. OCCLUDED ("inside") if A or B lies inside obstacles: every segment starts in a closed solid.
3. Witness search (corner pairs, 1024 random pairs, batched cast).
4. Without a verified free segment: single convex occluder, flat occluder (one triangle of an
   open mesh that every segment crosses), shell crossing (a closed convex
   mesh shell whose polytope every segment meets, with A or B outside it), heightfield curtain,
   parity shield;
   without a proof, 3072 more random pairs. A verified free and a verified blocked segment give
   PARTIAL ("witness").
5. Still undecided and budget left: split the larger box (where sampled free and blocked rays
   separate, else at the midpoint) and label the two sub-pairs recursively. All sub-pairs
   OCCLUDED (or all FULL) => the same for the pair ("split"): every segment A→B is a segment of
   one sub-pair. A verified witness of a sub-pair is a witness of the pair.
Everything else is UNKNOWN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.core.geometry import Box, lift_points
from planner.visibility import mesh_pieces, occluders, surfaces, witness
from planner.visibility.context import Context
from planner.visibility.geom import Shaft, lift_box, pair_seed
from planner.visibility.labels import Label, Segment, Status
from planner.world import Occupancy, World

CHILD_SAMPLES = 256  # random witness candidates per sub-pair


@dataclass(slots=True)
class _Run:
    budget: int
    tests: int = 0


def _blocked_inside(world: World, box: Box) -> bool:
    return world.box_occupancy(box) is Occupancy.BLOCKED


def occlusion_proof(
    ctx: Context, sh: Shaft, rng: np.random.Generator
) -> tuple[str | None, int]:
    """The first OCCLUDED proof found in cost order, and the tests spent."""
    ok, t = occluders.convex_occluder(ctx, sh)
    tests = t
    if ok:
        return "convex-occluder", tests
    ok, t = surfaces.flat_occluder(ctx, sh)
    tests += t
    if ok:
        return "flat-occluder", tests
    ok, t = mesh_pieces.shell_crossing(ctx, sh)
    tests += t
    if ok:
        return "shell-crossing", tests
    ok, t = occluders.curtain(ctx, sh)
    tests += t
    if ok:
        return "curtain", tests
    ok, t = occluders.parity(ctx, sh, rng)
    tests += t
    if ok:
        return "parity", tests
    return None, tests


def single_occluder(ctx: Context, a: Box, b: Box) -> tuple[bool, int]:
    """The cheapest OCCLUDED proof alone (one convex piece meets every segment A->B), for
    labels where only FULL matters but an OCCLUDED proof passes to the children.
    """
    return occluders.convex_occluder(ctx, Shaft(*lift_box(a), *lift_box(b)))


def label_fast(ctx: Context, a: Box, b: Box, *, seed: int = 0, budget: int = 64) -> Label:
    """Label the pair with the fast method (module docstring); deterministic for a seed."""
    run = _Run(budget=max(int(budget), 0))
    lab = _label(ctx, a, b, seed=seed, run=run, top=True)
    return lab.with_tests(run.tests)


def _label(ctx: Context, a: Box, b: Box, *, seed: int, run: _Run, top: bool) -> Label:
    world = ctx.world
    run.tests += 1
    if world.hull_free(a, b):
        return Label(status=Status.FULL, proof="hull")
    run.tests += 2
    if _blocked_inside(world, a) or _blocked_inside(world, b):
        return Label(status=Status.OCCLUDED, proof="inside")
    rng = np.random.default_rng(pair_seed(a, b, seed))
    n_first = 1024 if top else CHILD_SAMPLES
    s, batches = witness.search(world, a, b, rng=rng, n_random=n_first, n_more=0)
    run.tests += batches
    free: Segment | None = None
    blocked: Segment | None = None
    sh = None
    if s.any_free:
        free, t = witness.verified_free(world, a, b, s=s)
        run.tests += t
    if free is None:
        sh = Shaft(*lift_box(a), *lift_box(b))
        proof, t = occlusion_proof(ctx, sh, rng)
        run.tests += t
        if proof is not None:
            return Label(status=Status.OCCLUDED, proof=proof)
        if top:  # no proof: look harder for a line of sight before splitting
            s = witness.extend(world, a, b, rng=rng, samples=s, n=3072)
            run.tests += 1
            if s.any_free:
                free, t = witness.verified_free(world, a, b, s=s)
                run.tests += t
    if free is not None:
        if s.any_blocked:
            blocked, t = witness.verified_blocked(world, a, b, s=s)
            run.tests += t
        if blocked is None:  # no blocked sample: aim at a piece that meets the shaft
            sh = sh or Shaft(*lift_box(a), *lift_box(b))
            blocked, t = witness.blocked_through_pieces(ctx, a, b, sh=sh)
            run.tests += t
        if blocked is not None:
            return Label(
                status=Status.PARTIAL, proof="witness", free_segment=free, blocked_segment=blocked
            )
    return _split(ctx, a, b, seed=seed, run=run, s=s, free=free, blocked=blocked, sh=sh)


def _cut(box: Box, ax: int, c: float) -> tuple[Box, Box]:
    left = Box(box.lo, tuple(c if i == ax else v for i, v in enumerate(box.hi)))
    right = Box(tuple(c if i == ax else v for i, v in enumerate(box.lo)), box.hi)
    return left, right


def choose_split(
    ctx: Context, a: Box, b: Box, *, s: witness.Samples, sh: Shaft | None = None
) -> tuple[bool, Box, Box] | None:
    """Where to split the pair: (split a?, child 1, child 2), or None (both boxes are points).

    Candidate cuts: each box, each axis, 7 positions. Score: how well the children's sampled
    segments separate into groups that one convex occluder blocks entirely (a child all of whose
    segments one occluder blocks is likely provable), plus how well free and blocked samples
    separate. Ties (no information) fall back to the midpoint of the larger box's longest axis.
    """
    sizes = (float(np.max(a.size)), float(np.max(b.size)))
    if max(sizes) <= 0:
        return None
    split_a = sizes[0] >= sizes[1]
    box = a if split_a else b
    ax = int(np.argmax(box.size))
    best = (0.0, split_a, ax, (box.lo[ax] + box.hi[ax]) / 2.0)
    if len(s.p):
        sh = sh or Shaft(*lift_box(a), *lift_box(b))
        m = occluders.blocker_matrix(ctx, sh, p=lift_points(s.p), q=lift_points(s.q))
        m = m.astype(np.float64)
        n = len(m)  # the first samples only (bounded memory)
        blocked = s.blocked[:n]
        base = _score(m, np.ones(n, dtype=bool), blocked)
        longest = max(sizes)
        for which, bx, ends in ((True, a, s.p[:n]), (False, b, s.q[:n])):
            for k in range(bx.dims):
                if bx.size[k] <= 0:
                    continue
                for f in np.linspace(0.2, 0.8, 7):
                    c = bx.lo[k] + f * bx.size[k]
                    left = ends[:, k] < c
                    sc = (_score(m, left, blocked) + _score(m, ~left, blocked)) / 2.0 - base
                    sc *= 0.5 + 0.5 * bx.size[k] / longest
                    if sc > max(best[0], 0.05):
                        best = (sc, which, k, float(c))
    _, split_a, ax, c = best
    box = a if split_a else b
    if box.size[ax] <= 0:
        return None
    c1, c2 = _cut(box, ax, c)
    return split_a, c1, c2


def _score(m: np.ndarray, sel: np.ndarray, blocked: np.ndarray) -> float:
    """Share of the selected samples covered by the best single occluder, or 1 if the selection
    is all free (a likely FULL child); 0 for an empty selection.
    """
    n = int(sel.sum())
    if n == 0:
        return 0.0
    if not blocked[sel].any():
        return 1.0
    if m.shape[1] == 0:
        return 0.0
    return float(m[sel].sum(axis=0).max()) / n


def _split(
    ctx: Context,
    a: Box,
    b: Box,
    *,
    seed: int,
    run: _Run,
    s: witness.Samples,
    free: Segment | None,
    blocked: Segment | None,
    sh,
) -> Label:
    unknown = Label(status=Status.UNKNOWN, proof="none")
    if run.budget < 2:
        return unknown
    choice = choose_split(ctx, a, b, s=s, sh=sh)
    if choice is None:
        return unknown
    split_a, *parts = choice
    pairs = [(c, b) for c in parts] if split_a else [(a, c) for c in parts]
    run.budget -= 2
    kids = []
    for ca, cb in pairs:
        lab = _label(ctx, ca, cb, seed=seed, run=run, top=False)
        if lab.status is Status.PARTIAL:
            return Label(
                status=Status.PARTIAL,
                proof="split",
                free_segment=lab.free_segment,
                blocked_segment=lab.blocked_segment,
            )
        kids.append((ca, cb, lab))
        if lab.status is Status.UNKNOWN and not s.any_free:
            return unknown  # the pair cannot be proven OCCLUDED now; no free ray was seen
    statuses = {k[2].status for k in kids}
    if statuses == {Status.OCCLUDED}:
        return Label(status=Status.OCCLUDED, proof="split")
    if statuses == {Status.FULL}:
        return Label(status=Status.FULL, proof="split")
    # mixed: a FULL sub-pair gives free segments, an OCCLUDED one (or the samples) blocked ones
    world = ctx.world
    rng = np.random.default_rng(pair_seed(a, b, seed + 1))
    for ca, cb, lab in kids:
        if free is None and lab.status is Status.FULL:
            run.tests += 1
            c = (tuple(ca.center.tolist()), tuple(cb.center.tolist()))
            if witness.verify_free_segment(world, a, b, seg=c):
                free = c
    if free is None:
        return unknown
    if blocked is None and s.any_blocked:
        blocked, t = witness.verified_blocked(world, a, b, s=s)
        run.tests += t
    for ca, cb, lab in kids:
        if blocked is None and lab.status is Status.OCCLUDED:
            seg, t = witness.find_blocked(ctx, ca, cb, rng=rng)
            run.tests += t
            blocked = seg
    if blocked is None:
        return unknown
    return Label(status=Status.PARTIAL, proof="split", free_segment=free, blocked_segment=blocked)
