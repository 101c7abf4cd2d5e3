"""Labels over a process pool: one World per worker process, results identical to one worker.

FCL and embree objects do not pickle, so each worker rebuilds ``World(scene)`` once in its
initializer; only the scene (frozen dataclasses and arrays) and the boxes cross the process
boundary. Every pair's random stream derives from the pair and the seed
(:func:`planner.visibility.geom.pair_seed`), never from the order or the worker, so the labels
do not depend on ``workers`` or on chunking.
"""

from __future__ import annotations

import ast
import multiprocessing as mp
import os
import sys
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from functools import cache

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


def pool_usable() -> bool:
    """Whether worker processes can start here: they re-run the parent's ``__main__``.

    A ``forkserver``/``spawn`` worker first imports the parent's main module as
    ``__mp_main__``. That is harmless after ``python -c``, in a notebook or an interactive
    session (no main file), under ``python -m`` of a ``__main__`` module, and for a script
    whose top level only defines things and keeps its work under
    ``if __name__ == "__main__":``. It is not for a script that does its work at the top level
    (each worker would plan again and fail: ``BrokenProcessPool``) or for ``python -`` (the
    main file ``<stdin>`` does not exist). There labelling runs in this process instead:
    the same labels, one core.
    """
    main = sys.modules.get("__main__")
    spec = getattr(main, "__spec__", None)
    name = getattr(spec, "name", None)
    if name is not None:
        if name == "__main__" or name.endswith(".__main__"):
            return True  # multiprocessing does not re-run such a module
        path = getattr(spec, "origin", None)
    else:
        path = getattr(main, "__file__", None)
    if path is None:
        return True
    return _guarded(os.path.abspath(path))


@cache
def _guarded(path: str) -> bool:
    """Whether the script at ``path`` exists and runs nothing at import (see ``pool_usable``)."""
    try:
        with open(path, "rb") as fh:
            tree = ast.parse(fh.read())
    except (OSError, SyntaxError, ValueError):
        return False
    quiet = (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)
    for node in tree.body:
        if isinstance(node, ast.If) and "__name__" in ast.unparse(node.test):
            continue  # the ``if __name__ == "__main__":`` block
        if isinstance(node, quiet) and not any(
            isinstance(d, ast.Call) for d in getattr(node, "decorator_list", [])
        ):
            continue
        if not any(isinstance(n, ast.Call) for n in ast.walk(node)):
            continue  # docstrings, constants, plain assignments
        return False
    return True


def _init(scene: Scene) -> None:
    _WORKER["world"] = World(scene)


def _work(job: tuple) -> list[Label]:
    chunk, method, seed, budget = job
    w = _WORKER["world"]
    return [label_pair(w, a, b, method=method, seed=seed, budget=budget) for a, b in chunk]


def batches(pairs: list[tuple[Box, Box]], workers: int) -> list[list[tuple[Box, Box]]]:
    """``pairs`` cut into consecutive batches: about four per worker, at most 64 pairs each
    (the labels do not depend on the cut: each pair's random stream derives from the pair).
    """
    size = max(1, min(64, -(-len(pairs) // (4 * workers))))
    return [pairs[i : i + size] for i in range(0, len(pairs), size)]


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
        jobs = [(chunk, self.method, self.seed, self.budget) for chunk in batches(pairs, self.workers)]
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

