"""Label cache over lattice cells: Proposition 2 inheritance, witness carry-up, pooled labelling.

A label relates a cell to a target: a user region (``Box``) or another cell (robot-robot
visibility, stored once per unordered pair and re-oriented on ``get``). ``ensure`` fills the
missing labels in three passes (Algorithm 3):

1. Proposition 2, downwards: if an ancestor of the cell (for cell-cell pairs: an ancestor pair,
   either side) is FULL or OCCLUDED, the pair gets the same status with proof ``"inherited"``.
2. Upwards, only where it saves a computation: when the cell (or, for a cell pair, either
   side) has labelled children, all children FULL (OCCLUDED) make the parent FULL (OCCLUDED),
   and a PARTIAL child makes it PARTIAL with the child's verified witnesses (every segment
   from a child is a segment from the parent); proof ``"children"``, no test spent. (One FULL
   and one OCCLUDED child cannot occur: all siblings share the parent's centre point.)
3. The rest through ``planner.visibility.label_pair`` (Algorithm 1), over the scene's executor
   (``planner.visibility.executor.open_pool``: the local process pool or Ray tasks) that lives
   until ``close()``; identical to one worker (each pair's random stream derives from the pair
   and the seed, never from the batch, the worker or the executor).

``ensure(requests, need="full")`` asks only whether pairs are FULL (an atom that occurs only
positively in the NNF needs no more to plan pessimistically): it runs the hull test alone
(step 1 of Algorithm 1) and stores a non-FULL answer as UNKNOWN with proof ``"deferred"``.
A later ``ensure(..., need="any")`` replaces deferred labels by full ones.
"""

from __future__ import annotations

import dataclasses
import numbers
import time
import weakref
from collections.abc import Iterable, Iterator
from typing import Any

from planner.core.geometry import Box
from planner.lattice.octree import Lattice
from planner.visibility import Label, Status, context, label_pair
from planner.visibility.executor import Pool, open_pool, pool_pays
from planner.visibility.fast import single_occluder
from planner.visibility.pool import resolve_workers

DECIDED = (Status.FULL, Status.OCCLUDED)
DEFERRED = "deferred"  # proof of a label that only knows it is not FULL
UNVERIFIED = "unverified"  # proof of a label demoted because check could not re-prove it
MIN_POOL_BATCH = 8  # smaller batches are labelled in-process (same results, no IPC)
# a local pool starts once labelling has taken this long in-process: starting it (a World per
# worker) costs ~1.5 s on 2 cores, more than the labels of a small scene (same results either way)
POOL_AFTER_S = 1.0

Target = Box | int


def _reverse(label: Label) -> Label:
    """The same label seen from the other end (witness segments flipped)."""
    fs, bs = label.free_segment, label.blocked_segment
    return dataclasses.replace(
        label,
        free_segment=None if fs is None else (fs[1], fs[0]),
        blocked_segment=None if bs is None else (bs[1], bs[0]),
    )


class LabelStore:
    """Cached visibility labels between lattice cells and targets.

    Args:
        lattice: the cells.
        method: ``"fast"`` or ``"paper"`` (``planner.visibility.label_pair``).
        workers: processes for labelling; 0 = one per core, 1 = in-process (local executor).
        seed, budget: passed to ``label_pair`` for every pair.
        pool_after_s: a local pool starts only after this much labelling time in-process.

    Attributes:
        label_tests: elementary tests spent by labels computed or carried up here.
        label_time_s: wall time spent inside ``ensure`` (s).
        computed, inherited, carried: how many labels each pass produced.
    """

    def __init__(
        self,
        lattice: Lattice,
        *,
        method: str = "fast",
        workers: int = 0,
        seed: int = 0,
        budget: int = 64,
        pool_after_s: float = POOL_AFTER_S,
    ) -> None:
        if method not in ("fast", "paper"):
            raise ValueError(f"method must be 'fast' or 'paper', got {method!r}")
        self.lattice = lattice
        self.world = lattice.world
        self.method = method
        self.workers = resolve_workers(workers)
        self.seed = int(seed)
        self.budget = int(budget)
        self.pool_after_s = float(pool_after_s)
        self.label_tests = 0
        self.label_time_s = 0.0
        self.computed = 0
        self.inherited = 0
        self.carried = 0
        self._region: dict[tuple[int, Box], Label] = {}
        self._pair: dict[tuple[int, int], Label] = {}  # (low id, high id), oriented low -> high
        self._pool: Pool | None = None
        self._finalizer: weakref.finalize | None = None

    # ------------------------------------------------------------------ lifecycle
    def close(self) -> None:
        """Shut the worker pool down (labels stay available)."""
        if self._finalizer is not None:
            self._finalizer()
            self._finalizer = None
        self._pool = None

    def __enter__(self) -> LabelStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ------------------------------------------------------------------ lookup
    def _key(self, cid: int, target: Target) -> tuple[int, Any]:
        if isinstance(target, Box):
            if target.dims != self.lattice.dimensions:
                raise ValueError(f"target {target} must have {self.lattice.dimensions} coordinates")
            return (cid, target)
        if isinstance(target, numbers.Integral) and not isinstance(target, bool):
            t = int(target)
            return (cid, t) if cid <= t else (t, cid)
        raise TypeError(f"target must be a Box or a cell id, got {target!r}")

    def _lookup(self, key: tuple[int, Any]) -> Label | None:
        if isinstance(key[1], Box):
            return self._region.get(key)  # type: ignore[arg-type]
        return self._pair.get(key)

    def get(self, cid: int, target: Target) -> Label | None:
        """The cached label of (cell, target), oriented from the cell, or None."""
        cid = int(cid)
        key = self._key(cid, target)
        label = self._lookup(key)
        if label is not None and not isinstance(target, Box) and key[0] != cid:
            return _reverse(label)
        return label

    def status(self, cid: int, target: Target) -> Status | None:
        """The cached status of (cell, target), or None."""
        label = self._lookup(self._key(int(cid), target))
        return None if label is None else label.status

    def items(self) -> Iterator[tuple[tuple[int, Target], Label]]:
        """Every stored ((cell, target), label); cell pairs once, as (low id, high id)."""
        yield from self._region.items()
        yield from self._pair.items()

    def __len__(self) -> int:
        return len(self._region) + len(self._pair)

    def _put(self, key: tuple[int, Any], label: Label) -> None:
        if isinstance(key[1], Box):
            self._region[key] = label  # type: ignore[index]
        else:
            self._pair[key] = label

    def _boxes(self, key: tuple[int, Any]) -> tuple[Box, Box]:
        a, t = key
        return self.lattice.box(a), t if isinstance(t, Box) else self.lattice.box(t)

    # ------------------------------------------------------------------ ensure
    def is_deferred(self, cid: int, target: Target) -> bool:
        """True if the stored label of (cell, target) only says "not FULL" (``need="full"``)."""
        label = self._lookup(self._key(int(cid), target))
        return label is not None and label.proof == DEFERRED

    def ensure(self, requests: Iterable[tuple[int, Target]], *, need: str = "any") -> None:
        """Make ``get`` answer every requested (cell, target); see the module docstring.

        Args:
            requests: (cell id, target) pairs; a target is a region ``Box`` or a cell id.
            need: ``"any"`` for full labels (Algorithm 1), ``"full"`` when only FULL matters.
        """
        if need not in ("any", "full"):
            raise ValueError(f"need must be 'any' or 'full', got {need!r}")
        t0 = time.perf_counter()
        todo: dict[tuple[int, Any], None] = {}
        for cid, target in requests:
            key = self._key(int(cid), target)
            old = self._lookup(key)
            if old is None or (need == "any" and old.proof == DEFERRED):
                todo[key] = None
        remaining = []
        for key in todo:
            label = self._inherit(key)
            if label is not None:
                self._put(key, label)
                self.inherited += 1
                continue
            label = self._from_children(key)
            if label is not None:
                self._put(key, label)
                self.carried += 1
                self.label_tests += label.tests
                continue
            remaining.append(key)
        if need == "full":
            labels = [
                self._hull_only(*self._boxes(k), occluder=not isinstance(k[1], Box))
                for k in remaining
            ]
        else:
            labels = self._compute([self._boxes(k) for k in remaining])
        for key, label in zip(remaining, labels):
            self._put(key, label)
            self.label_tests += label.tests
        self.computed += len(remaining)
        self.label_time_s += time.perf_counter() - t0

    def demote(self, cid: int, target: Target) -> None:
        """Replace the label of (cell, target) by UNKNOWN (proof ``"unverified"``) for good: a
        FULL/OCCLUDED label the independent re-proof of ``check`` could not confirm. It is never
        recomputed and, being undecided, never inherited by the cell's children.
        """
        self._put(self._key(int(cid), target), Label(status=Status.UNKNOWN, proof=UNVERIFIED))

    def discard(self, key: tuple[int, Target]) -> None:
        """Forget the label of ``key`` as :meth:`items` gives it (``planner.lattice.invalidate``:
        a label an added obstacle may have made wrong); the next ``ensure`` computes it anew.
        """
        if isinstance(key[1], Box):
            self._region.pop(key, None)  # type: ignore[arg-type]
        else:
            self._pair.pop(key, None)  # type: ignore[arg-type]

    def refine(self, cid: int) -> list[int]:
        """Subdivide leaf ``cid``; later ``ensure`` calls inherit its FULL/OCCLUDED labels."""
        return self.lattice.subdivide(cid)

    # ------------------------------------------------------------------ pass 1: Prop. 2
    def _inherit(self, key: tuple[int, Any]) -> Label | None:
        a, t = key
        lat = self.lattice
        if isinstance(t, Box):
            for anc in lat.ancestors(a):
                label = self._region.get((anc, t))
                if label is not None and label.status in DECIDED:
                    return Label(status=label.status, proof="inherited", tests=0)
            return None
        side_a, side_b = lat.path_of(a), lat.path_of(t)
        for x in reversed(side_a):  # nearest ancestors first
            for y in reversed(side_b):
                if x == a and y == t:
                    continue
                label = self._pair.get((x, y) if x <= y else (y, x))
                if label is not None and label.status in DECIDED:
                    return Label(status=label.status, proof="inherited", tests=0)
        return None

    # ------------------------------------------------------------------ pass 2: carry up
    def _child_labels(self, key: tuple[int, Any]) -> list[list[Label | None]]:
        """Per split side, the labels of (child, other side) oriented from ``key[0]``."""
        a, t = key
        lat = self.lattice
        groups: list[list[Label | None]] = []
        if lat.children(a):
            groups.append([self.get(k, t) for k in lat.children(a)])
        if not isinstance(t, Box) and lat.children(t):
            groups.append([self.get(a, k) for k in lat.children(t)])
        return groups

    def _from_children(self, key: tuple[int, Any]) -> Label | None:
        groups = self._child_labels(key)
        if not groups:
            return None
        for group in groups:
            if all(lab is not None for lab in group):
                statuses = {lab.status for lab in group}  # type: ignore[union-attr]
                if len(statuses) == 1 and next(iter(statuses)) in DECIDED:
                    return Label(status=next(iter(statuses)), proof="children", tests=0)
        labels = [lab for group in groups for lab in group if lab is not None]
        for lab in labels:
            if lab.status is Status.PARTIAL and lab.free_segment and lab.blocked_segment:
                return Label(
                    status=Status.PARTIAL,
                    proof="children",
                    free_segment=lab.free_segment,
                    blocked_segment=lab.blocked_segment,
                    tests=0,
                )
        # A FULL child next to an OCCLUDED one cannot happen: siblings are closed boxes that
        # share the parent's centre, so a segment through it would be both free and blocked.
        return None

    # ------------------------------------------------------------------ pass 3: compute
    def _hull_only(self, a: Box, b: Box, *, occluder: bool) -> Label:
        """Step 1 of Algorithm 1: FULL (Proposition 1); else, for robot-robot pairs
        (``occluder``), OCCLUDED when a single convex piece blocks every segment (it passes
        to the children and decides impossible pair literals early), else a deferred UNKNOWN.
        """
        if self.world.hull_free(a, b):
            return Label(status=Status.FULL, proof="hull", tests=1)
        if not occluder:
            return Label(status=Status.UNKNOWN, proof=DEFERRED, tests=1)
        occluded, tests = single_occluder(context(self.world), a, b)
        if occluded:
            return Label(status=Status.OCCLUDED, proof="convex-occluder", tests=1 + tests)
        return Label(status=Status.UNKNOWN, proof=DEFERRED, tests=1 + tests)

    def _compute(self, pairs: list[tuple[Box, Box]]) -> list[Label]:
        if not pairs:
            return []
        local = self.world.scene.planner.executor != "ray"
        early = local and self._pool is None and self.label_time_s < self.pool_after_s
        if early or not pool_pays(
            self.world.scene, len(pairs), workers=self.workers, least=MIN_POOL_BATCH
        ):
            return [
                label_pair(self.world, a, b, method=self.method, seed=self.seed, budget=self.budget)
                for a, b in pairs
            ]
        if self._pool is None:
            pool = open_pool(
                self.world.scene,
                workers=self.workers,
                method=self.method,
                seed=self.seed,
                budget=self.budget,
            )
            self._pool = pool
            self._finalizer = weakref.finalize(self, pool.close)
        return self._pool.map(pairs)
