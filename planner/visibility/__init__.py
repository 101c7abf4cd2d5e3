"""Algorithm 1 (paper §4.2): FULL / OCCLUDED / PARTIAL / UNKNOWN labels between two boxes.

Two methods: ``fast`` (default; :mod:`planner.visibility.fast`) and ``paper`` (Algorithm 1 as
written; :mod:`planner.visibility.paper`). Both are sound: FULL only with conv(A ∪ B) proven
free, OCCLUDED only with a proof, PARTIAL only with a verified free and a verified blocked
segment; everything else is UNKNOWN.

>>> from planner.visibility import Status
>>> Status("FULL") is Status.FULL
True
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

from planner.geometry import Box
from planner.visibility import recheck, witness
from planner.visibility.labels import Label, Status
from planner.visibility.occluders import Context

METHODS = ("fast", "paper")
PAPER_PROOFS = frozenset({"bsp-graph", "lp"})

__all__ = ["Label", "Status", "label_pair", "label_pairs", "verify_label", "context", "METHODS"]

_CONTEXTS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def context(world) -> Context:
    """The per-world precomputation (built once per World object and cached with it)."""
    ctx = _CONTEXTS.get(world)
    if ctx is None:
        ctx = Context(world)
        _CONTEXTS[world] = ctx
    return ctx


def _check(world, a: Box, b: Box, method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    for name, box in (("a", a), ("b", b)):
        if not isinstance(box, Box):
            raise TypeError(f"{name}: expected a Box, got {type(box).__name__}")
        if box.dims != world.dimensions:
            raise ValueError(f"{name}: expected a {world.dimensions}D box, got {box}")


def label_pair(
    world, a: Box, b: Box, *, method: str = "fast", seed: int = 0, budget: int = 64
) -> Label:
    """Algorithm 1 for one pair of boxes (scene dimensions); deterministic for a given seed.

    Args:
        world: the ``planner.world.World``.
        a, b: the boxes (b may be a user region; either may be a point).
        method: ``"fast"`` or ``"paper"``.
        seed: the pair's random stream is derived from (a, b, seed), never from call order.
        budget: fast method: at most this many sub-pairs are labelled when splitting; paper
            method: scales the path / LP limits.
    Returns:
        the Label; ``tests`` counts the elementary tests spent.
    """
    _check(world, a, b, method)
    if method == "fast":
        from planner.visibility.fast import label_fast

        return label_fast(context(world), a, b, seed=seed, budget=budget)
    from planner.visibility.paper import label_paper

    return label_paper(context(world), a, b, seed=seed, budget=budget)


def verify_label(world, a: Box, b: Box, label: Label) -> bool:
    """Independent re-check of a label (used by ``planner.validate``).

    FULL and OCCLUDED by fresh proofs that share no assumption with the provers
    (:mod:`planner.visibility.recheck`: raw triangles, exact primitive pieces and each obstacle's
    membership predicate only); PARTIAL by re-verifying both witnesses (endpoints inside a and
    b, ``verify_free`` / ``verify_blocked``); UNKNOWN is True only if it claims nothing.
    """
    if label.status is Status.FULL:
        return recheck.full_again(world, a, b)
    if label.status is Status.PARTIAL:
        f, g = label.free_segment, label.blocked_segment
        if f is None or g is None:
            return False
        return witness.verify_free_segment(
            world, a, b, *f, tol=1e-7
        ) and witness.verify_blocked_segment(world, a, b, *g, tol=1e-7)
    if label.status is Status.OCCLUDED:
        return recheck.occluded_again(world, a, b)
    return label.free_segment is None and label.blocked_segment is None


def label_pairs(
    world,
    pairs: Sequence[tuple[Box, Box]],
    *,
    method: str = "fast",
    workers: int = 0,
    seed: int = 0,
    budget: int = 64,
) -> list[Label]:
    """Label many pairs over a process pool (``workers`` processes, 0 = one per core).

    Results are identical for any number of workers: each pair's randomness derives from the
    pair itself. Workers rebuild the World from ``world.scene`` once per process.
    """
    from planner.visibility.pool import run_pairs

    return run_pairs(world, pairs, method=method, workers=workers, seed=seed, budget=budget)
