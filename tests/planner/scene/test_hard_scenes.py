"""The paper-grade scenes (scenes/README.md): layout by hand-computed geometry, and planning.

``wildlife_count_hard.toml``: R is a wide low meadow, a ridge with a saddle hides a thin wedge
of the valley, G is in a cave seen only through a 1.5 m slit. ``industrial_survey_hard.toml``:
three turbines among 18 m hills, five regions around each turbine.
"""

from __future__ import annotations

import itertools
import math
import subprocess
import sys

import numpy as np
import pytest

from planner.core.geometry import Box
from planner.scene import load_scene
from planner.solve import solve_scene
from planner.validate import validate_plan
from planner.world import Occupancy, World
from tests.paths import REPO
from tests.planner.golden import NO_DEADLINE_S
from tests.planner.scene.test_generate import full_by_lp

WILD = REPO / "scenes" / "wildlife_count_hard.toml"
FARM = REPO / "scenes" / "industrial_survey_hard.toml"


def _grid(box: Box, n: int) -> list[np.ndarray]:
    """n^3 points of ``box`` (corners included)."""
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(box.lo, box.hi)]
    return [np.array(p) for p in itertools.product(*axes)]


# -- the wildlife valley ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def wild():
    scene = load_scene(WILD)
    return scene, World(scene)


def test_wildlife_hard_layout(wild) -> None:
    scene, world = wild
    assert scene.planner.base_depth == 0 and scene.spec.horizon is None
    assert scene.spec.formula.replace(" ", "") == "G!visible(x,R)&Fvisible(x,G)"
    R, G = scene.region("R").box, scene.region("G").box
    x = scene.robot("x")
    assert world.box_occupancy(Box.point(x.start), radius=x.radius) == Occupancy.FREE
    # the start is hidden from every sampled point of R (segments enter the ridge)
    assert all(world.verify_blocked(np.array(x.start), q) for q in _grid(R, 5))
    # the slit: the gap between the two rock boxes at y 46..48 is 1.5 m wide, wider than G
    # (0.8 m) and narrower than any 2 m cell grown by the drone's radius
    slit = Box.of([31.25, 46.0, 0.0], [32.75, 48.0, 5.0])
    inner = Box.of(slit.lo_arr + 1e-3, slit.hi_arr - 1e-3)  # closed boxes: touching is MIXED
    assert world.box_occupancy(inner) == Occupancy.FREE
    for dx in (-0.01, 0.01):
        edge = slit.lo_arr[0] + dx if dx < 0 else slit.hi_arr[0] + dx
        assert world.contains(np.array([[edge, 47.0, 2.0]]))[0]
    assert G.size[0] < slit.size[0] < 2.0 + 2 * x.radius
    # R sees the sky over the ridge and the valley floor through the saddle
    assert world.verify_free(np.array([32.0, 8.0, 3.9]), np.array([32.0, 40.0, 20.0]))
    assert world.verify_free(np.array([22.0, 14.0, 4.0]), np.array([22.0, 40.0, 1.0]))
    # ... but not the wedge under the saddle's line of sight, where the plan flies
    assert all(world.verify_blocked(np.array([22.0, 23.0, 1.5]), q) for q in _grid(R, 5))


def test_wildlife_hard_g_is_seen_only_by_small_cells_near_the_slit_axis(wild) -> None:
    """No 4 m cell sees G fully (so planning must refine); a 2 m cell on the slit's axis does."""
    scene, world = wild
    G = scene.region("G").box
    lo, size = scene.bounds.lo_arr, scene.bounds.size / 16
    for c in itertools.product(range(16), repeat=3):  # 4 x 4 x 2 m cells
        cell = Box(tuple(lo + np.array(c) * size), tuple(lo + (np.array(c) + 1) * size))
        if world.box_occupancy(cell) == Occupancy.FREE:
            assert not world.hull_free(cell, G), cell
    on_axis = Box.of([30, 22, 1], [32, 24, 2])
    assert world.hull_free(on_axis, G) and full_by_lp(world, on_axis, G)
    off_axis = Box.of([28, 22, 1], [30, 24, 2])
    assert not full_by_lp(world, off_axis, G)
    # the view point is hidden from R too (every sampled segment enters an obstacle)
    R = scene.region("R").box
    assert all(world.verify_blocked(p, q) for p in _grid(on_axis, 2) for q in _grid(R, 4))


@pytest.mark.slow
def test_wildlife_hard_plans_from_the_root_with_refinement(wild) -> None:
    scene, _ = wild
    res = solve_scene(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.found, res.reason
    assert res.stats is not None and res.stats.refinements > 0
    assert validate_plan(scene, res.to_json()) == []


# -- the wind farm ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def farm():
    scene = load_scene(FARM)
    return scene, World(scene)


def test_regenerating_reproduces_the_hard_farm_exactly() -> None:
    proc = subprocess.run(
        [sys.executable, "scenes/make_windfarm.py", "--hard", "--out", "-"],
        cwd=REPO,
        capture_output=True,
        text=True,
        check=True,
    )
    assert proc.stdout == FARM.read_text(encoding="utf-8")


def test_hard_farm_regions_surround_each_turbine(farm) -> None:
    scene, world = farm
    assert scene.planner.base_depth == 0 and scene.spec.horizon is None
    assert [r.name for r in scene.robots] == ["x", "y"]
    turbines = [o for o in scene.obstacles if o.kind == "turbine"]
    ground = next(o for o in scene.obstacles if o.kind == "heightmap")
    heights = np.asarray(ground.heights)
    step = scene.bounds.size[0] / (heights.shape[1] - 1)
    assert len(scene.regions) == 5 * len(turbines) == 15
    for k, t in enumerate(turbines, 1):
        base = np.array(t.position)
        hub = base + [0.0, 0.0, t.hub_height]
        yaw = math.radians(t.yaw_deg)
        u = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        v = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        got = {s: scene.region(f"t{k:02d}_{s}").box for s in ("front", "back", "left", "right")}
        for side, box in got.items():
            d = box.center - hub
            along, across = float(d @ u), float(d @ v)
            assert abs(d[2]) < 1e-2  # at hub height
            want = {
                "front": along > 4.2 and abs(across) < 1e-2,  # before the rotor plane
                "back": along < -1.2 and abs(across) < 1e-2,  # behind the tower
                "left": across > 3 and 0 < along < 4.2,  # beside the nacelle
                "right": across < -3 and 0 < along < 4.2,
            }[side]
            assert want, (k, side, along, across)
        foot = scene.region(f"t{k:02d}_base").box
        assert np.linalg.norm(foot.center[:2] - base[:2]) < 6  # in front of the tower foot
        # 0.5 m above the highest grid vertex of the terrain squares under it
        i0, j0 = np.floor(foot.lo_arr[:2] / step).astype(int)
        i1, j1 = np.ceil(foot.hi_arr[:2] / step).astype(int)
        assert foot.lo[2] == pytest.approx(heights[j0 : j1 + 1, i0 : i1 + 1].max() + 0.5, abs=2e-3)
    for g in scene.regions:  # every region is clear of the terrain and the turbines
        assert world.box_occupancy(g.box) == Occupancy.FREE, g.name


def test_hard_farm_terrain_is_steep_and_hides_turbines(farm) -> None:
    scene, world = farm
    ground = next(o for o in scene.obstacles if o.kind == "heightmap")
    relief = float(np.ptp(np.asarray(ground.heights)))
    hubs = [o.hub_height for o in scene.obstacles if o.kind == "turbine"]
    assert relief >= 0.75 * float(np.mean(hubs))
    # a hill hides whole turbines from low parts of the sky: every sampled segment from the
    # sky point to each hub-height region enters the terrain (obstacle 0) first
    hub_sides = ("front", "back", "left", "right")
    for k, sky in ((1, [62.0, 54.0, 16.0]), (3, [62.0, 62.0, 12.0])):
        for side in hub_sides:
            box = scene.region(f"t{k:02d}_{side}").box
            for q in _grid(box, 3):
                assert world.solid_at_segment(np.array(sky), q) == 0, (k, side, q)
    # (test_hard_farm_has_a_two_drone_view: from other cells they are fully visible)


def test_hard_farm_has_a_two_drone_view(farm) -> None:
    """Two free 4 m cells that together see every region fully (linear program per pair)."""
    scene, world = farm
    cells = [Box.of([8, 48, 60], [12, 52, 64]), Box.of([52, 0, 20], [56, 4, 24])]
    for c in cells:
        assert world.box_occupancy(c, radius=0.2) == Occupancy.FREE
    seen = {g.name for g in scene.regions for c in cells if full_by_lp(world, c, g.box)}
    assert seen == {g.name for g in scene.regions}


def test_bench_runs_the_easy_and_the_hard_variants() -> None:
    from execution.bench import DEFAULT_SCENES, HARD_SCENES

    names = {load_scene(REPO / p).name for p in DEFAULT_SCENES + HARD_SCENES}
    assert names == {
        "wildlife-count",
        "industrial-survey",
        "wildlife-count-hard",
        "industrial-survey-hard",
    }
