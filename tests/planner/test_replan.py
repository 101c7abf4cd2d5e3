"""Replanning on a kept lattice (``planner.replan``) and what an added box invalidates
(``planner.lattice.invalidate``).

Truth: a fresh ``World`` of the scene with the box (occupancy), the independent re-proofs of
``planner.visibility.verify_label`` on that world, exact segment-box clipping of densely
sampled segments, and ``planner.validate`` for every plan.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.replan import Replanner
from planner.scene import load_scene
from planner.solve import solve_scene
from planner.validate import validate_plan
from planner.visibility import Status, verify_label
from planner.world import World
from tests.paths import EXECUTION_DATA, GOLDEN
from tests.planner.golden import NO_DEADLINE_S

# a block in the last cell of the wall scene's first plan, from where the drone sees G
BOX = Box((6.0, 12.0, 0.0), (8.0, 16.0, 8.0))


@pytest.fixture(scope="module")
def planned():
    scene = load_scene(EXECUTION_DATA / "wall_one.toml")
    rp = Replanner(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    first = rp.plan()
    yield scene, rp, first
    rp.close()


def _segment_meets_box(p: np.ndarray, q: np.ndarray, box: Box) -> bool:
    """Exact slab clipping of segment pq against the closed box."""
    t0, t1 = 0.0, 1.0
    for i in range(3):
        d = q[i] - p[i]
        if d == 0.0:
            if not box.lo[i] <= p[i] <= box.hi[i]:
                return False
            continue
        a, b = (box.lo[i] - p[i]) / d, (box.hi[i] - p[i]) / d
        t0, t1 = max(t0, min(a, b)), min(t1, max(a, b))
    return t0 <= t1


def _some_segment_meets(a: Box, b: Box, box: Box, rng: np.random.Generator, n: int = 400) -> bool:
    pa = rng.uniform(a.lo_arr, a.hi_arr, size=(n, 3))
    pb = rng.uniform(b.lo_arr, b.hi_arr, size=(n, 3))
    return any(_segment_meets_box(p, q, box) for p, q in zip(pa, pb))


def test_a_second_plan_with_nothing_changed_relabels_nothing(planned) -> None:
    scene, rp, first = planned
    assert first.result.found and first.labels_reused == 0 and first.labels_computed > 0
    again = rp.plan()
    assert again.result.found
    assert again.labels_computed == 0 and again.label_tests == 0
    assert again.labels_reused == len(rp.store)
    assert again.result.cells == first.result.cells


def test_added_box_keeps_only_labels_that_stay_true_and_replans_around_it() -> None:
    scene = load_scene(EXECUTION_DATA / "wall_one.toml")
    rp = Replanner(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    try:
        first = rp.plan()
        assert first.result.found
        lat, store = rp._base[1], rp.store  # noqa: SLF001
        before = dict(store.items())
        inv = rp.add_obstacle(BOX)
        new_world = World(scene.with_box(BOX))
        kept = dict(store.items())
        dropped = [k for k in before if k not in kept]
        assert len(dropped) == inv.labels > 0 and len(kept) > 0
        rng = np.random.default_rng(5)

        def boxes(key):
            cid, t = key
            return lat.box(cid), t if isinstance(t, Box) else lat.box(t)

        # every kept FULL / PARTIAL label is re-proved on the world with the box; kept
        # OCCLUDED labels were blocked before, and a box never unblocks a segment
        for key, label in kept.items():
            if label.status in (Status.FULL, Status.PARTIAL):
                a, b = boxes(key)
                assert verify_label(new_world, a, b, label=label), (key, label)
        # the drop was not vacuous: a dropped FULL pair really has a segment through the box,
        # a dropped PARTIAL its free witness
        for k in dropped:
            label = before[k]
            if label.status is Status.FULL:
                assert _some_segment_meets(*boxes(k), BOX, rng), k
            else:
                p, q = (np.asarray(v, dtype=np.float64) for v in label.free_segment)
                assert label.status is Status.PARTIAL and _segment_meets_box(p, q, BOX), k
        assert any(before[k].status is Status.FULL for k in dropped)
        # cached occupancies agree with the new world (dropped ones are asked again)
        for radius, cache in lat._occ.items():  # noqa: SLF001
            for cid, kind in list(cache.items())[:400]:
                assert kind == new_world.box_occupancy(lat.box(cid), radius=radius).value, cid
        again = rp.plan()
        res = again.result
        assert res.found and again.labels_reused == len(kept)
        assert validate_plan(again.scene, res.to_json()) == []
        r = scene.robots[0].radius
        for row in res.cells:  # every cell is free for the drone: it keeps r clear of the box
            for cell in row.values():
                assert not cell.grown(r).intersects(BOX), cell
    finally:
        rp.close()


def test_replan_reading_stored_pair_labels_decides_like_a_fresh_planner() -> None:
    # g09: a wall splits the two robots, so "F visible(x, y)" is infeasible. The first planning
    # leaves OCCLUDED robot-robot labels in the store; the replan's optimistic plan assumed one
    # of them before its problem listed it, and listing an already stored label computes
    # nothing: the loop read that as "nothing learned" and stopped with budget_exhausted.
    # Truth: a fresh planner on the same scene (box included) proves infeasible.
    scene = load_scene(GOLDEN / "g09_wall_apart_2d.toml")
    box = Box((4.6172323356578, 14.571315876840771), (5.845880515720143, 17.021543109972846))
    rp = Replanner(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    try:
        assert rp.plan().result.status.value == "infeasible"
        rp.add_obstacle(box)
        again = rp.plan().result
    finally:
        rp.close()
    fresh = solve_scene(scene.with_box(box), workers=1, time_limit_s=NO_DEADLINE_S)
    assert fresh.status.value == "infeasible"
    assert again.status == fresh.status, again.reason
