"""Algorithm 1 (paper §4.2) for one box pair: choose the method, label, re-verify a label.

``label_pair`` runs the ``fast`` (:mod:`planner.visibility.fast`) or the ``paper``
(:mod:`planner.visibility.paper`) method on the world's :class:`~planner.visibility.context.Context`
(built once per World, kept in the World); ``verify_label`` re-derives a label's claim with
fresh proofs (used by ``planner.validate``). Many pairs: :mod:`planner.visibility.executor`.
"""

from __future__ import annotations

from planner.core.geometry import Box
from planner.visibility import recheck, witness
from planner.visibility.context import context
from planner.visibility.fast import label_fast
from planner.visibility.geom import one_blas_thread
from planner.visibility.labels import Label, Status
from planner.visibility.paper import label_paper
from planner.world import World

METHODS = ("fast", "paper")


def _check(world: World, a: Box, b: Box, *, method: str) -> None:
    if method not in METHODS:
        raise ValueError(f"method: expected one of {METHODS}, got {method!r}")
    for name, box in (("a", a), ("b", b)):
        if not isinstance(box, Box):
            raise TypeError(f"{name}: expected a Box, got {type(box).__name__}")
        if box.dims != world.dimensions:
            raise ValueError(f"{name}: expected a {world.dimensions}D box, got {box}")


def label_pair(
    world: World, a: Box, b: Box, *, method: str = "fast", seed: int = 0, budget: int = 64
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
    _check(world, a, b, method=method)
    label = label_fast if method == "fast" else label_paper
    with one_blas_thread():  # the same rounding with any thread count (geom.one_blas_thread)
        return label(context(world), a, b, seed=seed, budget=budget)


def verify_label(world: World, a: Box, b: Box, *, label: Label) -> bool:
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
            world, a, b, seg=f, tol=1e-7
        ) and witness.verify_blocked_segment(world, a, b, seg=g, tol=1e-7)
    if label.status is Status.OCCLUDED:
        return recheck.occluded_again(world, a, b)
    return label.free_segment is None and label.blocked_segment is None
