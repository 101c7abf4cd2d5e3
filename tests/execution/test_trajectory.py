"""Plan -> reference trajectory: stays in the planned cells, one robot moves at a time."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from gymnasium import spaces

from execution.tracking import Tracker
from execution.trajectory import (
    box_distance,
    build_trajectory,
    crossing_points,
    excursion,
    leg_duration,
)
from planner.core.errors import PlanFileError
from planner.core.geometry import Box
from tests.paths import EXECUTION_DATA as DATA


def _plan(name: str) -> dict:
    return json.loads((DATA / name).read_text())


def _box(c) -> Box:
    return Box.of(c["min"], c["max"])


def test_leg_duration_matches_kinematics():
    # 10 m at 2 m/s with 2 m/s^2: 1 s up, 4 s cruise (8 m... 2 x 1 m ramps), 1 s down
    assert leg_duration(10.0, 2.0, 2.0) == pytest.approx(6.0)
    # 1 m never reaches cruise: two ramps of 0.5 m each, t = sqrt(2 * 0.5 / 2) each
    assert leg_duration(1.0, 2.0, 2.0) == pytest.approx(2.0 * math.sqrt(0.5))
    assert leg_duration(0.0, 2.0, 2.0) == 0.0


def test_crossing_points_on_face_and_inside_next_cell():
    a = Box.of((0, 0, 0), (4, 4, 4))
    b = Box.of((4, 0, 0), (8, 4, 4))
    f, q = crossing_points(a, b, np.array([1.0, 3.9, 0.05]), margin=0.25, depth=0.5)
    assert f[0] == 4.0  # on the shared face x = 4
    assert 0.25 <= f[1] <= 3.75 and 0.25 <= f[2] <= 3.75  # kept off the face's edges
    assert f[1] == pytest.approx(3.75) and f[2] == pytest.approx(0.25)  # nearest such point
    assert q[0] == pytest.approx(4.5) and b.contains_point(q)
    with pytest.raises(PlanFileError):
        crossing_points(a, Box.of((5, 0, 0), (8, 4, 4)), np.zeros(3))


def test_reference_stays_in_planned_cells_and_follows_plan_order():
    plan = _plan("wall_two.plan.json")
    starts = {"x": [2.0, 2.0, 3.0], "y": [6.0, 2.0, 8.0]}
    tr = build_trajectory(plan, starts, cruise=2.0, accel=2.0)
    cells = [{r: _box(step[r]) for r in plan["robots"]} for step in plan["cells"]]
    ts = np.linspace(0.0, tr.duration + 1.0, 4001)
    moving_order = []
    last_step = 0
    for t in ts:
        k = tr.step_at(t)
        assert k >= last_step  # plan steps never go back
        last_step = k
        speeds = {}
        for r in plan["robots"]:
            ref = tr.reference(r, t)
            # the reference lies in the planned cells of steps k or k+1 (exactly, no tolerance)
            allowed = [cells[k][r]] + ([cells[k + 1][r]] if k + 1 < len(cells) else [])
            assert excursion(allowed, ref.position) == 0.0
            assert excursion(ref.cells, ref.position) == 0.0
            speeds[r] = float(np.linalg.norm(ref.velocity))
            assert speeds[r] <= 2.0 + 1e-9
        movers = [r for r, v in speeds.items() if v > 1e-9]
        assert len(movers) <= 1  # one robot at a time
        if movers and (not moving_order or moving_order[-1] != (k, movers[0])):
            moving_order.append((k, movers[0]))
    # y keeps its cell at step 0 -> 1; afterwards x then y within each step
    assert moving_order == [(0, "x"), (1, "x"), (1, "y"), (2, "x"), (2, "y"), (3, "x"), (3, "y")]
    assert tr.step_at(tr.duration) == 4 and tr.steps == 4
    for r in plan["robots"]:
        end = tr.reference(r, tr.duration + 5.0)
        assert cells[-1][r].contains_point(end.position) and not end.velocity.any()


def test_reference_velocity_is_the_derivative_of_position():
    plan = _plan("wall_one.plan.json")
    tr = build_trajectory(plan, {"x": [2.0, 2.0, 3.0]})
    h = 1e-5
    for t in np.linspace(0.01, tr.duration - 0.01, 300):
        fd = (tr.reference("x", t + h).position - tr.reference("x", t - h).position) / (2 * h)
        assert np.allclose(fd, tr.reference("x", t).velocity, atol=1e-3)
    # durations add up: every transition's time is the sum of its legs
    total = sum(leg.t1 - leg.t0 for leg in tr.legs["x"])
    assert total == pytest.approx(tr.duration)


def test_bad_plans_are_rejected():
    plan = _plan("wall_one.plan.json")
    jump = dict(plan, cells=[plan["cells"][0], plan["cells"][2]])
    with pytest.raises(PlanFileError, match="face-adjacent"):
        build_trajectory(jump, {"x": [2.0, 2.0, 3.0]})
    with pytest.raises(PlanFileError):
        build_trajectory(dict(plan, cells=[{"x": {"min": [0, 0]}}]), {"x": [2.0, 2.0, 3.0]})


def test_box_distance():
    b = Box.of((0, 0, 0), (1, 1, 1))
    assert box_distance(b, (0.5, 0.5, 0.5)) == 0.0
    assert box_distance(b, (2.0, 0.5, 0.5)) == pytest.approx(1.0)
    assert box_distance(b, (2.0, 2.0, 0.5)) == pytest.approx(math.sqrt(2.0))


def test_tracker_velocity_law_and_clipping():
    plan = _plan("wall_one.plan.json")
    tr = build_trajectory(plan, {"x": [2.0, 2.0, 3.0]})
    space = spaces.Box(-3.0, 3.0, (3,), dtype=np.float32)
    trk = Tracker(tr, spaces={"x": space}, kp=2.0)
    t = 1.0
    ref = tr.reference("x", t)
    pos = ref.position + np.array([0.1, -0.2, 0.0])
    act = trk.action("x", t, pos)
    assert act.dtype == np.float32
    assert np.allclose(act, ref.velocity + 2.0 * np.array([-0.1, 0.2, 0.0]), atol=1e-6)
    far = trk.action("x", t, ref.position + 100.0)
    assert np.all(far == -3.0)  # clipped into the space
    wp = Tracker(tr, action_type="waypoint", spaces={"x": spaces.Box(0, 16, (3,))})
    assert np.allclose(wp.action("x", t, pos), ref.position)


def test_tracker_2d_pads_the_altitude():
    plan = {
        "robots": ["a"],
        "cells": [{"a": {"min": [0, 0], "max": [2, 2]}}, {"a": {"min": [2, 0], "max": [4, 2]}}],
    }
    tr = build_trajectory(plan, {"a": [1.0, 1.0]})
    space = spaces.Box(-3.0, 3.0, (3,), dtype=np.float32)
    act = Tracker(tr, spaces={"a": space}).action("a", 0.5, [1.0, 1.0], dt=1 / 48)
    assert act.shape == (3,) and act[2] == 0.0 and act[0] > 0.0
