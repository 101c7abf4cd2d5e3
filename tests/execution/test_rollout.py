"""Flying plans in the PettingZoo environment: verdicts, excursions, faults, determinism.

Truth comes from the plan's cells and from exact geometry (``planner.world``), not from the
rollout's own bookkeeping.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from execution.faults import parse_push
from execution.report import check_report
from execution.rollout import rollout
from execution.trajectory import excursion
from planner.core.errors import InputError
from planner.core.geometry import Box
from planner.scene import load_scene
from planner.world import World
from tests.paths import EXECUTION_DATA as DATA


@pytest.fixture(scope="module")
def one():
    return load_scene(DATA / "wall_one.toml"), json.loads((DATA / "wall_one.plan.json").read_text())


@pytest.fixture(scope="module")
def two():
    return load_scene(DATA / "wall_two.toml"), json.loads((DATA / "wall_two.plan.json").read_text())


@pytest.fixture(scope="module")
def calm_one(one):
    scene, plan = one
    return rollout(scene, plan, seed=3)


def _cells(plan, k, r):
    c = plan["cells"][k][r]
    return Box.of(c["min"], c["max"])


def _check_inside_planned_cells(rep, plan):
    """Every tick's position lies in the cells of its plan step (or the next), up to the excursion."""
    worst = 0.0
    last = len(plan["cells"]) - 1
    for r, pts in rep["trajectory"].items():
        for p, k in zip(pts, rep["plan_step"]):
            cells = [_cells(plan, k, r)] + ([_cells(plan, k + 1, r)] if k < last else [])
            worst = max(worst, excursion(cells, p))
    assert worst <= rep["max_cell_excursion_m"] + 1e-6
    return worst


def test_flies_the_plan_and_satisfies_the_spec(one, calm_one):
    scene, plan = one
    rep = calm_one.report
    assert check_report(rep) == []
    assert rep["verdict"] == "SATISFIED" and rep["collisions"] == []
    assert rep["stop_reason"] == "completed" and rep["steps_reached"] == rep["plan_steps"] == 4
    assert rep["violation_tick"] is None and rep["violation_atom"] is None
    ticks = np.asarray(rep["ticks"])
    assert ticks[0] == 0.0 and np.allclose(np.diff(ticks), 1 / 48, atol=1e-6)
    assert rep["sim_time_s"] == pytest.approx(ticks[-1])
    # the flight realises the cell trace: each plan step appears, in order, and ends in the last cell
    assert sorted(set(rep["plan_step"])) == [0, 1, 2, 3, 4]
    _check_inside_planned_cells(rep, plan)
    assert rep["max_cell_excursion_m"] < 0.1
    end = rep["trajectory"]["x"][-1]
    assert _cells(plan, 4, "x").contains_point(end)
    # the plan comparison agrees: every certificate atom held where it was relied upon
    cmp_ = rep["plan_comparison"]
    assert cmp_["all_held"] and cmp_["first_failure"] is None
    assert set(cmp_["relied_atoms"]) == {"visible(x,R)", "visible(x,G)"}
    assert all(v is True for v in cmp_["held"]["visible(x,R)"])  # relied on at every tick


def test_monitored_atoms_match_exact_geometry(one, calm_one):
    scene, _ = one
    rep = calm_one.report
    world = World(scene)
    r_box, g_box = scene.region("R").box, scene.region("G").box
    pts = rep["trajectory"]["x"]
    for i in range(0, len(pts), 37):
        # never seen by R: every segment to R's corners is blocked (exact float64 test)
        assert all(world.segment_blocked(pts[i], c) for c in r_box.corners())
        assert rep["atoms"]["visible(x,R)"][i] is False
    # the last position sees all of G (the exact cone test)
    assert world.hull_free(Box.point(pts[-1]), g_box)
    assert rep["atoms"]["visible(x,G)"][-1] is True


def test_push_into_view_is_violated_at_that_tick(one):
    scene, plan = one
    res = rollout(scene, plan, seed=3, pushes=[parse_push("200:0,0,7", dims=3, robots=["x"])])
    rep = res.report
    assert check_report(rep) == []
    assert rep["verdict"] == "VIOLATED" and rep["stop_reason"] == "violation"
    assert rep["violation_tick"] == 200 and len(rep["ticks"]) == 201
    assert rep["violation_atom"] == "visible(x,R)" and rep["violation_atoms"] == ["visible(x,R)"]
    assert (
        rep["atoms"]["visible(x,R)"][199] is False
        and rep["atoms"]["visible(x,R)"][200] is not False
    )
    # truth: from the pushed position some segment to R is verifiably free
    p = np.asarray(rep["trajectory"]["x"][200])
    assert p[2] > 9.0
    world = World(scene)
    targets = Box.of((13, 2, 1), (16, 14, 2)).corners()
    assert any(world.verify_free(p, q, margin=1e-3) for q in targets)
    assert rep["plan_comparison"]["first_failure"]["tick"] == 200
    assert rep["max_cell_excursion_m"] > 4.0  # the push left the planned cell


def test_push_into_an_obstacle_is_a_collision(one):
    scene, plan = one
    # at tick 150 the drone has just entered cell 1 (x in [4, 8]): 5 m along +x is inside the wall
    rep = rollout(scene, plan, pushes=[parse_push("150:5,0,0@x", dims=3, robots=["x"])]).report
    assert rep["stop_reason"] == "collision" and rep["verdict"] != "SATISFIED"
    assert rep["collisions"] and rep["collisions"][0]["robot"] == "x"
    assert rep["collisions"][0]["with"] == "obstacle 0"
    assert 150 <= rep["collisions"][0]["tick"] <= 152


def test_same_seed_same_report(one):
    scene, plan = one
    a = rollout(scene, plan, seed=11, wind=0.6).report
    b = rollout(scene, plan, seed=11, wind=0.6).report
    c = rollout(scene, plan, seed=12, wind=0.6).report
    a.pop("wall_time_s"), b.pop("wall_time_s"), c.pop("wall_time_s")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert a["trajectory"] != c["trajectory"]  # the gusts are seeded: another seed, another flight
    assert a["faults"] == {"wind": 0.6, "push": []}


def test_two_drones_move_one_at_a_time(two):
    scene, plan = two
    rep = rollout(scene, plan, seed=0).report
    assert rep["verdict"] == "SATISFIED" and rep["collisions"] == []
    _check_inside_planned_cells(rep, plan)
    dt = rep["ticks"][1] - rep["ticks"][0]
    speed = {
        r: np.linalg.norm(np.diff(np.asarray(p), axis=0), axis=1) / dt
        for r, p in rep["trajectory"].items()
    }
    both = (speed["x"] > 0.3) & (speed["y"] > 0.3)
    assert not both.any()  # never two drones under way at once
    # y keeps its cell during step 0 -> 1: it holds still while x flies
    step0 = np.asarray(rep["plan_step"][1:]) == 0
    assert speed["x"][step0].max() > 1.0 and speed["y"][step0].max() < 0.1
    # both see G at the end: the conjunction held at the last tick
    assert rep["atoms"]["visible(x,G)"][-1] is True and rep["atoms"]["visible(y,G)"][-1] is True


@pytest.mark.parametrize(
    ("text", "dims", "msg"),
    [
        ("200:0,0", 3, "3 components"),
        ("200:0,0,1", 2, "2 components"),
        ("x:0,0,1", 3, "STEP:DX,DY,DZ"),
        ("0:0,0,1", 3, ">= 1"),
        ("5:a,b,c", 3, "numbers"),
        ("5:1,2,3@z", 3, "unknown robot"),
        ("5:1,2,inf", 3, "finite"),
    ],
)
def test_bad_push_names_the_option_and_value(text, dims, msg):
    with pytest.raises(InputError) as err:
        parse_push(text, dims=dims, robots=["x", "y"])
    line = err.value.one_line()
    assert line.startswith("--push: ") and msg in line and repr(text) in line


def test_push_syntax_accepts_robot_lists():
    p = parse_push(" 12 : 1.5,-2,0 @ x,y", dims=3, robots=["x", "y"])
    assert (p.tick, p.delta, p.robots) == (12, (1.5, -2.0, 0.0), ("x", "y"))
    assert parse_push("3:1,1", dims=2, robots=["x"]).robots is None


def test_waypoint_actions_also_fly_the_plan(one):
    scene, plan = one
    rep = rollout(scene, plan, action_type="waypoint").report
    assert rep["verdict"] == "SATISFIED" and rep["stop_reason"] == "completed"
    assert _check_inside_planned_cells(rep, plan) < 0.25
