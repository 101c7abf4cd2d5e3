"""Replanning during a flight: one planner's lattice and labels kept from plan to plan.

:class:`Replanner` plans like :func:`planner.solve.solve_scene` and keeps the World, the
lattice and the label store afterwards. A later :meth:`Replanner.plan` call plans again from
other starts (the drones' positions) for another formula (the obligation the monitor has
left, ``planner.ltl.obligation``) on the same lattice: every label and every free/blocked
answer computed so far is reused, only what the new problem reads and nobody computed yet is
computed. :meth:`Replanner.add_obstacle` inserts a box into the planner's world and drops
exactly the answers the box can have made wrong (``planner.world.invalidate``; the argument
is in ``docs/refinement.md``, "Obstacles added at run time"). Every plan returned was
validated by ``planner.validate`` against the scene as it now is (added boxes, new starts,
remaining formula), as every plan of ``solve_scene`` is.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from planner.core.geometry import Box
from planner.core.model import Scene
from planner.lattice import LabelStore, Lattice
from planner.lattice.invalidate import Invalidation, invalidate
from planner.ltl import Formula, to_text
from planner.plan import PlanResult
from planner.solve import Ingredients, _Planner
from planner.world import World


@dataclass(frozen=True, slots=True, kw_only=True)
class Replan:
    """One planning of a :class:`Replanner`.

    Attributes:
        result: the plan (status ``found``, validated) or why there is none.
        scene: the scene it was planned for (added boxes, starts, remaining formula).
        labels_reused: labels already in the store when planning began (none were relabelled).
        labels_computed: labels computed by this planning (new or dropped by an added box).
        label_tests: elementary visibility tests spent by this planning.
        planning_s: wall time of this planning in s.
    """

    result: PlanResult
    scene: Scene
    labels_reused: int
    labels_computed: int
    label_tests: int
    planning_s: float


class Replanner:
    """A planner whose lattice and labels outlive one plan (module docstring).

    Args:
        scene: the loaded scene.
        method, encoding, workers, time_limit_s, ingredients, progress: as for
            :func:`planner.solve.solve_scene` (``time_limit_s`` applies to each planning).
    """

    def __init__(
        self,
        scene: Scene,
        *,
        method: str | None = None,
        encoding: str | None = None,
        workers: int | None = None,
        time_limit_s: float | None = None,
        ingredients: Ingredients | None = None,
        progress: Callable[[str], None] | None = None,
    ) -> None:
        opts = scene.planner
        self.scene = scene  # the world as it now is: the scene's obstacles and the added boxes
        self.method = method or opts.method
        self.encoding = encoding or opts.encoding
        self.workers = opts.workers if workers is None else workers
        self.time_limit_s = opts.time_limit_s if time_limit_s is None else time_limit_s
        self.ingredients = ingredients or Ingredients()
        self.progress = progress
        self._base: tuple[World, Lattice, LabelStore] | None = None
        self._demoted_full = False  # some planning demoted a FULL label (planner.solve)
        self.added: list[Box] = []

    @property
    def store(self) -> LabelStore | None:
        """The label store (None before the first plan)."""
        return None if self._base is None else self._base[2]

    def problem_scene(
        self, *, formula: Formula | None = None, starts: Mapping[str, Sequence[float]] | None = None
    ) -> Scene:
        """The scene of a planning: the current world, ``starts`` (robot -> position; others
        keep theirs) and ``formula`` (default: the scene's).
        """
        scene = self.scene
        if formula is not None:
            scene = dataclasses.replace(
                scene, spec=dataclasses.replace(scene.spec, formula=to_text(formula))
            )
        if starts:
            robots = tuple(
                dataclasses.replace(r, start=_inside(scene.bounds, starts[r.name]))
                if r.name in starts
                else r
                for r in scene.robots
            )
            scene = dataclasses.replace(scene, robots=robots)
        return scene

    def plan(
        self, *, formula: Formula | None = None, starts: Mapping[str, Sequence[float]] | None = None
    ) -> Replan:
        """Plan from ``starts`` for ``formula`` (defaults: the scene's) on the kept lattice."""
        t0 = time.perf_counter()
        scene = self.problem_scene(formula=formula, starts=starts)
        store = self.store
        reused = len(store) if store is not None else 0
        computed0 = store.computed if store is not None else 0
        tests0 = store.label_tests if store is not None else 0
        p = _Planner(
            scene,
            self.method,
            self.encoding,
            workers=self.workers,
            time_limit_s=self.time_limit_s,
            progress=self.progress,
            ingredients=self.ingredients,
            reuse=self._base,
        )
        if self._base is None:
            self._base = (p.world, p.lattice, p.store)
        p.demoted_full = self._demoted_full  # a FULL set aside earlier forbids "infeasible"
        result = p.run()
        self._demoted_full = p.demoted_full
        return Replan(
            result=result,
            scene=scene,
            labels_reused=reused,
            labels_computed=p.store.computed - computed0,
            label_tests=p.store.label_tests - tests0,
            planning_s=time.perf_counter() - t0,
        )

    def add_obstacle(self, box: Box) -> Invalidation:
        """Insert a solid box into the planner's world; drop the answers it can have changed.

        Returns what was dropped (labels and cell occupancies); everything else is kept.
        """
        if box.dims != self.scene.dimensions:
            raise ValueError(f"box {box} must have {self.scene.dimensions} coordinates")
        self.scene = self.scene.with_box(box)
        self.added.append(box)
        if self._base is None:
            return Invalidation()
        world, lattice, store = self._base
        new_world = World(self.scene)
        store.close()  # labelling workers hold the old world
        lattice.world = store.world = new_world
        self._base = (new_world, lattice, store)
        return invalidate(lattice, store, box)

    def close(self) -> None:
        """Shut the labelling workers down (the lattice and labels stay)."""
        if self._base is not None:
            self._base[2].close()


def _inside(bounds: Box, p: Sequence[float]) -> tuple[float, ...]:
    """The point clamped into the bounds (a drone a hair outside still has a start cell)."""
    return tuple(min(max(float(v), lo), hi) for v, lo, hi in zip(p, bounds.lo, bounds.hi))
