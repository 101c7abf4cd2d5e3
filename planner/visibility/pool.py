"""Labels over a process pool: one World per worker process, results identical to one worker.

FCL and embree objects do not pickle, so each worker rebuilds ``World(scene)`` once in its
initializer; only the scene (frozen dataclasses and arrays) and the boxes cross the process
boundary. Every pair's random stream derives from the pair and the seed
(:func:`planner.visibility.geom.pair_seed`), never from the order or the worker, so the labels
do not depend on ``workers`` or on chunking.
"""

from __future__ import annotations

import multiprocessing as mp
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

from planner.core.geometry import Box
from planner.core.model import Scene
from planner.visibility.labelling import label_pair
from planner.visibility.labels import Label
from planner.world import World

# The World of this worker process: set by the pool initializer in each worker (the only way
# ProcessPoolExecutor hands state to its tasks); never used in the parent.
_WORKER: dict[str, World] = {}
MIN_POOL_PAIRS = 32  # fewer pairs are labelled in this process (start-up would dominate)


def _context() -> mp.context.BaseContext:
    """``forkserver`` where available (workers fork from a clean server that has imported the
    planner once; no threads or FCL/embree state are inherited), else ``spawn``.
    """
    if "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(
            ["planner.world", "planner.visibility.fast", "planner.visibility.paper"]
        )
        return ctx
    return mp.get_context("spawn")


def _init(scene: Scene) -> None:
    _WORKER["world"] = World(scene)


def _work(job: tuple) -> list[Label]:
    chunk, method, seed, budget = job
    w = _WORKER["world"]
    return [label_pair(w, a, b, method=method, seed=seed, budget=budget) for a, b in chunk]


def resolve_workers(workers: int) -> int:
    """0 = one per core; negative is an error."""
    if workers < 0:
        raise ValueError(f"workers: must be >= 0, got {workers}")
    return workers or os.cpu_count() or 1


class LabelPool:
    """A reusable pool of labelling processes for one scene (use as a context manager).

    >>> # with LabelPool(world.scene, workers=2) as pool: labels = pool.map(pairs)
    """

    def __init__(
        self, scene: Scene, *, workers: int = 0, method: str = "fast", seed: int = 0, budget: int = 64
    ) -> None:
        self.workers = resolve_workers(workers)
        self.method, self.seed, self.budget = method, seed, budget
        self._ex = ProcessPoolExecutor(
            max_workers=self.workers, mp_context=_context(), initializer=_init, initargs=(scene,)
        )

    def map(self, pairs: Sequence[tuple[Box, Box]]) -> list[Label]:
        pairs = list(pairs)
        if not pairs:
            return []
        size = max(1, min(64, -(-len(pairs) // (4 * self.workers))))
        jobs = [
            (pairs[i : i + size], self.method, self.seed, self.budget)
            for i in range(0, len(pairs), size)
        ]
        out: list[Label] = []
        for labels in self._ex.map(_work, jobs):
            out.extend(labels)
        return out

    def close(self) -> None:
        self._ex.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> LabelPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def label_pairs(
    world: World,
    pairs: Sequence[tuple[Box, Box]],
    *,
    method: str = "fast",
    workers: int = 0,
    seed: int = 0,
    budget: int = 64,
) -> list[Label]:
    """Label many pairs over a process pool (``workers`` processes, 0 = one per core).

    Results are identical for any number of workers: each pair's randomness derives from the
    pair itself. In this process when one worker suffices or the job is small (fewer than
    ``MIN_POOL_PAIRS`` pairs), else over a :class:`LabelPool`, whose workers rebuild the World
    from ``world.scene`` once per process.
    """
    pairs = list(pairs)
    n = min(resolve_workers(workers), len(pairs))
    if n <= 1 or len(pairs) < MIN_POOL_PAIRS:
        return [label_pair(world, a, b, method=method, seed=seed, budget=budget) for a, b in pairs]
    with LabelPool(world.scene, workers=n, method=method, seed=seed, budget=budget) as pool:
        return pool.map(pairs)
