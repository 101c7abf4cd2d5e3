"""Closed-loop flight (``execution.closed_loop``): a push and an added box force replans; a box
that leaves no plan stops the drones in hover; ``--add-obstacle`` input; the wildlife count.

Truth: the plans' own cells and exact box containment (``planner.core.geometry``), a fresh
``planner.validate`` of every replanned plan against a scene built here, and a fresh
``planner.ltl.Monitor`` over the recorded atoms for the verdict.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
from rerun.chunk import RrdReader

import envs
from execution.cli import main
from execution.closed_loop import Executor, ReplanOptions
from execution.faults import parse_push
from execution.plot import plot_run
from execution.recording import record_run
from execution.rollout import FlightOptions, rollout
from execution.trajectory import build_trajectory, excursion
from planner.core.geometry import Box
from planner.ltl import Monitor, Verdict, parse
from planner.replan import Replanner
from planner.scene import load_scene
from planner.validate import validate_plan
from tests.paths import EXECUTION_DATA as DATA
from tests.paths import REPO
from tests.planner.golden import NO_DEADLINE_S

SCENE = DATA / "wall_one.toml"
PLAN = DATA / "wall_one.plan.json"
SEALS_G = Box((0.0, 12.5, 0.0), (3.5, 16.0, 3.0))  # encloses G: nothing can ever see it all


def _cells(plan, k, r="x"):
    c = plan["cells"][k][r]
    return Box.of(c["min"], c["max"])


def _fresh_planned(scene):
    rp = Replanner(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    return rp, rp.plan().result.to_json()


def _monitor_verdict(formula: str, atoms: dict, n: int, *, finish: bool = False) -> Verdict:
    m = Monitor(parse(formula))
    for i in range(n):
        m.step({a: v[i] for a, v in atoms.items()})
    return m.finish() if finish else m.verdict


@pytest.fixture(scope="module")
def pushed():
    scene = load_scene(SCENE)
    rp, plan = _fresh_planned(scene)
    push = parse_push("60:0,3,0", dims=3, robots=["x"])
    opts = FlightOptions(dynamics="kinematic", pushes=[push])
    try:
        res = Executor(scene, plan, options=opts, replanner=rp).run()
    finally:
        rp.close()
    return scene, plan, opts, res


def test_a_push_forces_a_replan_from_where_the_drone_is(pushed) -> None:
    scene, plan, opts, res = pushed
    rep = res.report
    pts = rep["trajectory"]["x"]
    # the push put the drone more than the tolerance outside the cells planned for tick 60
    k = rep["plan_step"][60]
    allowed = [_cells(plan, k), _cells(plan, min(k + 1, len(plan["cells"]) - 1))]
    assert excursion(allowed, pts[60]) > 0.5
    (entry, *_) = rep["replans"]
    assert entry["trigger"] == "excursion" and entry["trigger_tick"] == 60
    assert entry["status"] == "found" and entry["steps"] >= 1
    assert entry["labels_reused"] > 0 and entry["planning_s"] >= 0
    tick, new = res.versions[0]
    assert tick == entry["tick"]
    # the new plan starts in a cell that holds the drone's position at the replan tick and is
    # valid for the scene with that start and the remaining formula (validated afresh here)
    here = tuple(entry["starts"]["x"])
    assert np.allclose(here, pts[tick], atol=1e-4)  # the report rounds positions
    assert _cells(new, 0).contains_point(np.asarray(here))
    robots = (dataclasses.replace(scene.robots[0], start=here),)
    spec = dataclasses.replace(scene.spec, formula=entry["formula"])
    assert validate_plan(dataclasses.replace(scene, robots=robots, spec=spec), new) == []
    # after the replan the drone stays in the new plan's cells
    after = [
        excursion([_cells(new, j) for j in range(len(new["cells"]))], p) for p in pts[tick:]
    ]
    assert max(after) < 0.2
    assert rep["verdict"] == "SATISFIED" and rep["stop_reason"] == "completed"
    # a completed run: the monitor's finite-trace value of the whole trace
    assert rep["verdict"] == _monitor_verdict(scene.spec.formula, rep["atoms"], len(pts), finish=True)
    # the same push without the closed loop replans nothing (and the report has no replans)
    fixed = rollout(scene, plan, options=opts).report
    assert "replans" not in fixed and fixed["max_cell_excursion_m"] > 0.5


def test_recording_and_picture_show_the_plan_versions_and_the_replan(pushed, tmp_path) -> None:
    scene, plan, _, res = pushed
    rep = res.report
    path = tmp_path / "r.rrd"
    assert record_run(
        path, scene, plan, report=rep, cells=res.trajectory.cells, reference=res.reference,
        attitudes=res.attitudes, world=res.world, versions=res.versions,
    )
    texts, entities = [], set()
    for chunk in RrdReader(path).stream():
        entities.add(chunk.entity_path.replace("\\", ""))
        if chunk.entity_path.endswith("log/events"):
            texts += [str(v) for v in chunk.to_record_batch().to_pylist()]
    assert {"/world/plan/cells", "/world/plan/v1/cells", "/status/replans"} <= entities
    assert any("replan at tick" in t for t in texts) and any("excursion" in t for t in texts)
    fig = plot_run(scene, plan, rep)
    diamonds = [ln for ax in fig.axes for ln in ax.lines if ln.get_marker() == "D"]
    assert len(diamonds) == len(fig.axes) * len(rep["replans"])  # one per replan per view
    (x, y) = diamonds[0].get_xdata()[0], diamonds[0].get_ydata()[0]
    assert (x, y) == tuple(rep["trajectory"]["x"][rep["replans"][0]["tick"]][:2])


def test_an_atom_that_contradicts_the_certificate_forces_a_replan() -> None:
    # the plan was made for the scene; the drone flies a world with one more wall, between the
    # plan's last cell and G, that the planner did not know about
    scene = load_scene(SCENE)
    plan = json.loads(PLAN.read_text())
    wall = Box((3.2, 12.0, 0.0), (3.6, 16.0, 12.0))
    world = scene.with_box(wall)
    last, goal = _cells(plan, len(plan["cells"]) - 1), scene.region("G").box
    rng = np.random.default_rng(3)
    p = rng.uniform(last.lo_arr, last.hi_arr, size=(200, 3))
    q = rng.uniform(goal.lo_arr, goal.hi_arr, size=(200, 3))
    t = (wall.lo_arr[0] - p[:, 0]) / (q[:, 0] - p[:, 0])  # where each segment crosses x = 3.2
    cross = p + t[:, None] * (q - p)
    hits = np.all((cross[:, 1:] >= wall.lo_arr[1:]) & (cross[:, 1:] <= wall.hi_arr[1:]), axis=1)
    assert hits.any()  # by hand: the wall blocks sight lines the plan's FULL label relied on
    rp = Replanner(world, workers=1, time_limit_s=NO_DEADLINE_S)
    try:
        res = Executor(world, plan, options=FlightOptions(dynamics="kinematic"), replanner=rp).run()
    finally:
        rp.close()
    rep = res.report
    (entry, *_) = rep["replans"]
    assert entry["trigger"] == "atom" and "visible(x,G)" in entry["detail"]
    assert rep["atoms"]["visible(x,G)"][entry["trigger_tick"]] is not True
    assert entry["status"] == "found" and rep["verdict"] == "SATISFIED"


def test_a_box_that_leaves_no_plan_stops_the_drone_in_hover() -> None:
    scene = load_scene(SCENE)
    rp, plan = _fresh_planned(scene)
    ex = Executor(scene, plan, options=FlightOptions(dynamics="kinematic"), replanner=rp)
    ex.add_obstacle(SEALS_G, tick=30)
    try:
        res = ex.run()
    finally:
        rp.close()
    rep = res.report
    (entry,) = rep["replans"]
    assert entry["trigger"] == "obstacle" and entry["trigger_tick"] == 30
    assert entry["status"] == "infeasible"
    assert entry["reason"].startswith(f"infeasible from tick {entry['tick']}")
    assert rep["stop_reason"] == "infeasible" and res.versions == []
    n = len(rep["ticks"])
    assert rep["verdict"] == _monitor_verdict(scene.spec.formula, rep["atoms"], n)
    assert rep["verdict"] != "SATISFIED"
    # safe hover: from the trigger on the drone stays near where it was and comes to rest
    pts = np.asarray(rep["trajectory"]["x"])
    assert np.linalg.norm(pts[30:] - pts[30], axis=1).max() < 0.3
    assert np.linalg.norm(pts[-1] - pts[-2]) < 0.01


def test_cli_infeasible_replan_exits_1_with_the_tick(tmp_path, capsys) -> None:
    outs = ["--report", str(tmp_path / "r.json"), "--plot", str(tmp_path / "r.png")]
    outs += ["--record", str(tmp_path / "r.rrd")]
    box = "30:0,12.5,0:3.5,16,3"
    rc = main(["run", str(SCENE), "--plan", str(PLAN), "--add-obstacle", box, *outs])
    out = capsys.readouterr().out
    assert rc == 1
    assert "infeasible from tick" in out and "(infeasible)" in out
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["stop_reason"] == "infeasible" and rep["replans"][0]["status"] == "infeasible"
    assert rep["faults"]["add_obstacle"] == [{"tick": 30, "min": [0, 12.5, 0], "max": [3.5, 16, 3]}]


@pytest.mark.parametrize(
    ("value", "needle"),
    [
        ("30:0,0,0:1,1", "3 coordinates"),
        ("0:0,0,0:1,1,1", "TICK must be a control tick >= 1"),
        ("x:0,0,0:1,1,1", "must be TICK:X0,Y0,Z0:X1,Y1,Z1"),
        ("30:0,0,0", "must be TICK:X0,Y0,Z0:X1,Y1,Z1"),
        ("30:a,0,0:1,1,1", "must be numbers"),
        ("30:0,0,0:1,1,nan", "finite"),
        ("30:2,0,0:1,1,1", "above the first"),
        ("30:100,100,100:101,101,101", "outside the scene bounds"),
    ],
)
def test_bad_add_obstacle_exits_2_before_any_work(tmp_path, capsys, value, needle) -> None:
    rc = main(["run", str(SCENE), "--add-obstacle", value, "--report", str(tmp_path / "r.json")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1
    assert err[0].startswith("parkrangers: error:") and "--add-obstacle" in err[0]
    assert repr(value) in err[0] and needle in err[0]
    assert list(tmp_path.iterdir()) == []


def test_env_reset_options_insert_a_box_at_its_tick_and_the_next_reset_removes_it() -> None:
    box = Box((10.0, 10.0, 0.0), (12.0, 12.0, 4.0))
    env = envs.parallel_env(scene=load_scene(SCENE), dynamics="kinematic")
    try:
        env.reset(seed=0, options={"add_obstacles": [(3, box)]})
        n = len(env.scene.obstacles)
        centre = np.asarray([[11.0, 11.0, 2.0]])
        for tick in (1, 2):
            env.step({})
            assert len(env.scene.obstacles) == n and not env.world.contains(centre)[0], tick
        env.step({})
        assert len(env.scene.obstacles) == n + 1 and env.world.contains(centre)[0]
        assert env.atom_monitor.world is env.world and env.engine.world is env.world
        env.reset(seed=0)
        assert len(env.scene.obstacles) == n and not env.world.contains(centre)[0]
    finally:
        env.close()


def test_wildlife_obstacle_on_the_next_cell_replans_and_stays_out_of_it() -> None:
    scene = load_scene(REPO / "scenes" / "wildlife_count.toml")
    rp, plan = _fresh_planned(scene)
    # the box covers the next planned cell, inserted just after the drone entered step 1
    traj = build_trajectory(plan, {"x": scene.robots[0].start}, cruise=2.0, accel=1.5)
    tick = int((traj.step_times[1] + 0.25) * 48)
    box = _cells(plan, 2)
    try:
        ex = Executor(scene, plan, options=FlightOptions(seed=0), replanner=rp)
        ex.add_obstacle(box, tick=tick)
        rep = ex.run().report
    finally:
        rp.close()
    assert rep["replans"] and rep["replans"][0]["trigger"] == "obstacle"
    assert rep["verdict"] == "SATISFIED" and not rep["collisions"]
    pts = np.asarray(rep["trajectory"]["x"][tick:])
    inside = np.all((pts >= box.lo_arr) & (pts <= box.hi_arr), axis=1)
    assert not inside.any()
    fixed = rollout(scene, plan, seed=0, obstacles=[(tick, box)]).report
    assert fixed["verdict"] != "SATISFIED"


def test_a_replan_out_of_budget_is_not_reported_infeasible() -> None:
    # the same box, but the replan gets no time: it ends budget_exhausted, which proves nothing
    # (a longer planning may find a plan), so the reason must not say "infeasible"
    scene = load_scene(SCENE)
    rp, plan = _fresh_planned(scene)
    rp.time_limit_s = 1e-9
    ex = Executor(scene, plan, options=FlightOptions(dynamics="kinematic"), replanner=rp)
    ex.add_obstacle(SEALS_G, tick=30)
    try:
        rep = ex.run().report
    finally:
        rp.close()
    (entry,) = rep["replans"]
    assert entry["status"] == "budget_exhausted"
    assert entry["reason"].startswith(f"no plan (budget_exhausted) from tick {entry['tick']}")
    assert "infeasible" not in entry["reason"].split(":")[0]


def test_a_box_after_the_replan_budget_still_replans_around_it() -> None:
    # with no replans left for excursions / atoms, a box on the next planned cell must still
    # replan: flying on would cross the box (the old plan fails validation on the new world)
    scene = load_scene(REPO / "scenes" / "wildlife_count.toml")
    rp, plan = _fresh_planned(scene)
    traj = build_trajectory(plan, {"x": scene.robots[0].start}, cruise=2.0, accel=1.5)
    tick = int((traj.step_times[1] + 0.25) * 48)
    box = _cells(plan, 2)
    assert validate_plan(scene.with_box(box), plan) != []
    opts = FlightOptions(seed=0, dynamics="kinematic")
    ex = Executor(scene, plan, options=opts, replanner=rp, settings=ReplanOptions(max_replans=0))
    ex.add_obstacle(box, tick=tick)
    try:
        rep = ex.run().report
    finally:
        rp.close()
    assert [e["trigger"] for e in rep["replans"]] == ["obstacle"]
    assert not rep["collisions"]
