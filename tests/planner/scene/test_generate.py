"""The wind-farm generator and the solvability of the two paper scenes.

Solvability is checked on the uniform base lattice with tests written here, independent of the
visibility code: FULL by a linear program (conv(cell ∪ region) ∩ piece = ∅ for every convex
piece of every obstacle), OCCLUDED by one convex piece meeting the interior of all 64
corner-to-corner segments (strong occlusion: a convex set blocking the corner segments
blocks every segment between the boxes).
"""

from __future__ import annotations

import collections
import itertools
import subprocess
import sys
import tomllib

import numpy as np
import pytest
from scipy.optimize import linprog

from planner.core.geometry import Box
from planner.scene import TurbineObstacle, load_scene, scene_from_dict
from planner.scene.generate import (
    base_cells_reachable,
    grid_shape,
    survey_formula,
    survey_witness,
    to_toml,
    windfarm,
)
from planner.world import World
from tests.paths import HANG_S, REPO

# -- independent geometry --------------------------------------------------------------------


def hull_meets_piece(a: Box, b: Box, piece, *, delta: float = 1e-6) -> bool:
    """LP: is there a point in conv(corners of a and b) that satisfies the piece's planes?"""
    c = np.vstack([a.corners(), b.corners()])
    n = len(c)
    planes = piece.planes
    a_ub = planes[:, :3] @ c.T  # n·(sum λ c) <= d + delta
    res = linprog(
        np.zeros(n),
        A_ub=a_ub,
        b_ub=planes[:, 3] + delta,
        A_eq=np.ones((1, n)),
        b_eq=[1.0],
        bounds=(0, None),
        method="highs",
    )
    return res.status == 0


def full_by_lp(world: World, a: Box, b: Box) -> bool:
    lo = np.minimum(a.lo_arr, b.lo_arr)
    hi = np.maximum(a.hi_arr, b.hi_arr)
    for p in world.pieces:
        if np.any(p.vertices.min(0) > hi + 1e-6) or np.any(p.vertices.max(0) < lo - 1e-6):
            continue
        if hull_meets_piece(a, b, p):
            return False
    return True


def segment_in_piece_interior(
    p: np.ndarray, q: np.ndarray, planes: np.ndarray, margin: float = 1e-6
) -> bool:
    """Does the segment p-q pass through {x : n·x <= d - margin for every plane}?"""
    t0, t1 = 0.0, 1.0
    d = q - p
    for row in planes:
        num = row[3] - margin - row[:3] @ p
        den = row[:3] @ d
        if abs(den) < 1e-15:
            if num < 0:
                return False
        elif den > 0:
            t1 = min(t1, num / den)
        else:
            t0 = max(t0, num / den)
        if t0 > t1:
            return False
    return True


def occluded_by_one_piece(world: World, a: Box, b: Box) -> bool:
    ca, cb = a.corners(), b.corners()
    return any(
        all(segment_in_piece_interior(p, q, piece.planes) for p in ca for q in cb)
        for piece in world.pieces
    )


# -- the generator ---------------------------------------------------------------------------


def test_regenerating_reproduces_the_shipped_scene_exactly() -> None:
    proc = subprocess.run(
        [sys.executable, "scenes/make_windfarm.py", "--out", "-"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == (REPO / "scenes" / "industrial_survey.toml").read_text()


def test_generator_is_seeded_and_round_trips_through_toml() -> None:
    a, b, c = windfarm(seed=0), windfarm(seed=0), windfarm(seed=1)
    assert a == b and a != c
    assert tomllib.loads(to_toml(a)) == a
    assert tomllib.loads(to_toml(c, header="two\nlines")) == c


@pytest.mark.parametrize(("turbines", "drones"), [(16, 2), (32, 4), (64, 8), (5, 1), (64, 16)])
def test_scaled_farms_are_valid_scenes(turbines: int, drones: int) -> None:
    doc = windfarm(turbines, drones, seed=3)
    scene = scene_from_dict(doc)  # full validation, incl. formula names and free starts
    cols, rows = grid_shape(turbines)
    assert cols * rows >= turbines and cols >= rows
    assert scene.obstacle_counts() == {"heightmap": 1, "turbine": turbines}
    assert len(scene.robots) == drones and len(scene.regions) == 2 * turbines
    side = scene.bounds.hi[0]
    assert scene.bounds.size.tolist() == [side, side, side]
    assert scene.planner.base_depth == 0  # planning starts from the root
    assert side / 2 ** (scene.planner.max_depth - 2) == 8.0  # 2 m cells at max depth
    f = scene.spec.formula
    assert f.startswith("F (") and f.count("visible(") == drones * 2 * turbines
    starts = {tuple(r.start) for r in scene.robots}
    assert len(starts) == drones  # every drone has its own start spot


def test_regions_are_clear_of_their_turbine_and_on_its_rotor_axis() -> None:
    scene = load_scene(REPO / "scenes" / "industrial_survey.toml")
    world = World(scene)
    turbines = [o for o in scene.obstacles if isinstance(o, TurbineObstacle)]
    assert len(turbines) == 16 and len(scene.regions) == 32
    for t, front, back in zip(turbines, scene.regions[::2], scene.regions[1::2]):
        u = np.array([np.cos(np.radians(t.yaw_deg)), np.sin(np.radians(t.yaw_deg)), 0.0])
        hub = np.asarray(t.position) + [0, 0, t.hub_height]
        assert np.allclose(front.box.center, hub + 8.0 * u, atol=1e-3)
        assert np.allclose(back.box.center, hub - 4.5 * u, atol=1e-3)
        for g in (front, back):
            assert world.box_occupancy(g.box.grown(0.5)).value == "free"
    # hub heights ~20-25 m above the ground, turbines standing in the terrain
    assert all(19.9 <= t.hub_height <= 24.1 for t in turbines)
    assert all(world.contains(np.array([t.position]))[0] for t in turbines)


# -- solvability -----------------------------------------------------------------------------


@pytest.mark.slow
def test_industrial_survey_has_a_witness_checked_by_lp() -> None:
    scene = load_scene(REPO / "scenes" / "industrial_survey.toml")
    world = World(scene)
    witness = survey_witness(scene, world)
    assert witness is not None and witness["steps"] <= scene.spec.horizon_bound
    seen = set()
    for robot in scene.robots:
        entry = witness["cells"][robot.name]
        cell = Box.of(entry["cell"]["min"], entry["cell"]["max"])
        reach = base_cells_reachable(
            world, robot.start, robot.radius, steps=scene.spec.horizon_bound
        )
        assert any(b == cell and d == entry["steps"] for d, b in reach.values())
        for name in entry["sees"]:
            assert full_by_lp(world, cell, scene.region(name).box), (robot.name, name)
        seen |= set(entry["sees"])
    assert seen == {r.name for r in scene.regions}
    # the starts alone do not see everything: the drones must move
    starts = [Box.point(r.start) for r in scene.robots]
    assert not all(any(world.hull_free(s, g.box) for s in starts) for g in scene.regions)


def test_wildlife_count_has_a_hidden_route_to_a_view_of_g() -> None:
    """BFS over free base cells, every cell proved hidden from R, ending where G is FULL."""
    scene = load_scene(REPO / "scenes" / "wildlife_count.toml")
    world = World(scene)
    robot = scene.robot("x")
    R, G = scene.region("R").box, scene.region("G").box
    reach = base_cells_reachable(world, robot.start, robot.radius, steps=scene.spec.horizon_bound)
    hidden = {c for c, (_, box) in reach.items() if occluded_by_one_piece(world, box, R)}
    first = min(reach, key=lambda c: reach[c][0])
    assert first in hidden  # step 0 is hidden too
    prev = {first: None}
    queue = collections.deque([first])
    goal = None
    while queue:
        c = queue.popleft()
        if full_by_lp(world, reach[c][1], G):
            goal = c
            break
        for axis, d in itertools.product(range(3), (-1, 1)):
            nb = tuple(v + d if i == axis else v for i, v in enumerate(c))
            if nb in hidden and nb not in prev:
                prev[nb] = c
                queue.append(nb)
    assert goal is not None
    path = [goal]
    while prev[path[-1]] is not None:
        path.append(prev[path[-1]])
    assert 2 <= len(path) - 1 <= scene.spec.horizon_bound
    # the shortcut is not free: G is not visible from the start, and flying north at the
    # start altitude meets a cell R sees through the saddle (a verified free segment)
    assert not world.hull_free(Box.point(robot.start), G)
    exposed = Box.of([48, 48, 12], [56, 56, 16])
    assert world.box_occupancy(exposed, radius=robot.radius).value == "free"
    assert world.verify_free(np.array([4.0, 24.0, 6.0]), exposed.center)


def test_large_survey_formula_parses_to_the_same_conjunction() -> None:
    from planner.ltl import parse
    from planner.ltl.ast import And, Eventually

    def conjuncts(f):
        return conjuncts(f.left) + conjuncts(f.right) if isinstance(f, And) else [f]

    regions = [f"t{k:03d}" for k in range(512)]  # 256 turbines: past the parser's depth limit
    f = parse(survey_formula(["x", "y"], regions))
    assert isinstance(f, Eventually)
    want = [parse(f"visible(x, {r}) | visible(y, {r})") for r in regions]
    assert conjuncts(f.arg) == want  # same terms, same order
    small = survey_formula(["x"], ["a", "b", "c"])
    assert small == "F ((visible(x, a)) & (visible(x, b)) & (visible(x, c)))"
