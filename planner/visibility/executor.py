"""Which engine labels many pairs: the local process pool (default) or Ray tasks.

The scene's ``[planner] executor`` chooses (``parkrangers ... --executor`` overrides it):
``"local"`` is :class:`planner.visibility.pool.LabelPool`, ``"ray"`` is
:class:`planner.visibility.ray_pool.RayLabelPool` (imported only then, so Ray is needed only
by those who ask for it). Both take a scene, label batches of pairs with one World per worker
process and return exactly the labels of :func:`planner.visibility.labelling.label_pair`, in
order: each pair's random stream derives from the pair and the seed, never from the worker,
the batch or the engine.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from planner.core.geometry import Box
from planner.core.model import Scene
from planner.visibility.labelling import label_pair
from planner.visibility.labels import Label
from planner.visibility.pool import MIN_POOL_PAIRS, LabelPool, pool_usable, resolve_workers
from planner.world import World


class Pool(Protocol):
    """What both engines offer: ``map`` (labels in the order of the pairs) and ``close``."""

    def map(self, pairs: Sequence[tuple[Box, Box]]) -> list[Label]: ...

    def close(self) -> None: ...


def open_pool(
    scene: Scene, *, workers: int = 0, method: str = "fast", seed: int = 0, budget: int = 64
) -> Pool:
    """The labelling pool the scene's ``[planner] executor`` names (close it when done)."""
    if scene.planner.executor == "ray":
        from planner.visibility.ray_pool import RayLabelPool

        return RayLabelPool(
            scene,
            workers=workers,
            method=method,
            seed=seed,
            budget=budget,
            address=scene.planner.ray_address,
        )
    return LabelPool(scene, workers=workers, method=method, seed=seed, budget=budget)


def pool_pays(scene: Scene, n_pairs: int, *, workers: int, least: int) -> bool:
    """Whether ``n_pairs`` pairs go to a pool rather than being labelled in this process.

    Ray: every batch of at least ``least`` pairs (its workers do not re-run ``__main__``, and
    the cluster, not ``workers``, sets how many there are). Local: also more than one worker
    and worker processes that can start here (:func:`planner.visibility.pool.pool_usable`).
    """
    if n_pairs < least:
        return False
    if scene.planner.executor == "ray":
        return True
    return resolve_workers(workers) > 1 and pool_usable()


def label_pairs(
    world: World,
    pairs: Sequence[tuple[Box, Box]],
    *,
    method: str = "fast",
    workers: int = 0,
    seed: int = 0,
    budget: int = 64,
) -> list[Label]:
    """Label many pairs over the scene's executor (``workers`` processes, 0 = one per core).

    Results are identical for any number of workers and either executor: each pair's
    randomness derives from the pair itself. In this process when the job is small (fewer
    than ``MIN_POOL_PAIRS`` pairs) or, for the local pool, one worker suffices or worker
    processes cannot start here (:func:`pool_pays`); else over :func:`open_pool`, whose workers
    build the World from ``world.scene`` once per process.
    """
    pairs = list(pairs)
    n = min(resolve_workers(workers), len(pairs))
    if not pool_pays(world.scene, len(pairs), workers=n, least=MIN_POOL_PAIRS):
        return [label_pair(world, a, b, method=method, seed=seed, budget=budget) for a, b in pairs]
    pool = open_pool(world.scene, workers=n, method=method, seed=seed, budget=budget)
    try:
        return pool.map(pairs)
    finally:
        pool.close()
