"""Refinement from the root: the same verdict from every starting depth, sound bounds.

The multi-robot corpus (``tests/golden/m*.toml``, no ``base_depth``, no ``spec.horizon``) is
planned from every base depth 0..max_depth; each found plan passes the independent validator
and every infeasible verdict names its bounds. The known answers are in answers.toml.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path
from unittest import mock

import pytest

import planner.solve as solve_module
from planner import smt
from planner.core.geometry import Box
from planner.lattice import LabelStore, Lattice
from planner.ltl import nnf, parse
from planner.refine.abstraction import Abstraction
from planner.scene import load_scene
from planner.solve import WIDEST, Ingredients, solve_scene
from planner.validate import validate_plan
from planner.world import Occupancy, World
from tests.paths import SCENES
from tests.planner.golden import NO_DEADLINE_S

GOLDEN = Path(__file__).resolve().parent.parent / "golden"
ANSWERS = tomllib.loads((GOLDEN / "answers.toml").read_text())
CORPUS = sorted(p.stem for p in GOLDEN.glob("m*.toml"))
# the sealed shell refines every cell to max depth from any coarser start (~70 rounds): its
# coarsest and finest starts bound the rest
DEPTHS = {"m06_sealed_3d": (0, 3)}


def _cases():
    for name in CORPUS:
        scene = load_scene(GOLDEN / f"{name}.toml")
        for d in DEPTHS.get(name, range(scene.planner.max_depth + 1)):
            yield pytest.param(name, d, id=f"{name}-base{d}")


def _at_depth(name: str, depth: int):
    scene = load_scene(GOLDEN / f"{name}.toml")
    return scene, dataclasses.replace(
        scene, planner=dataclasses.replace(scene.planner, base_depth=depth)
    )


def test_corpus_covers_teams_dimensions_and_both_verdicts():
    scenes = [load_scene(GOLDEN / f"{n}.toml") for n in CORPUS]
    assert {s.dimensions for s in scenes} == {2, 3}
    assert {len(s.robots) for s in scenes} >= {2, 3, 4}
    assert {ANSWERS[n]["status"] for n in CORPUS} == {"found", "infeasible"}
    for s in scenes:  # from the root by default, horizon grown by the planner
        assert s.planner.base_depth == 0 and s.spec.horizon is None


@pytest.mark.parametrize(("name", "depth"), list(_cases()))
def test_same_verdict_from_every_base_depth(name: str, depth: int):
    _, scene = _at_depth(name, depth)
    res = solve_scene(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.status == ANSWERS[name]["status"], (name, depth, res.reason)
    if res.found:
        assert validate_plan(scene, res.to_json()) == []
    else:
        doc = res.to_json()
        assert doc["bounds"]["max_depth"] == scene.planner.max_depth
        assert "max_depth" in res.reason


def test_meeting_needs_shared_coarse_cells():
    """Two robots in one coarse cell: the optimistic problem must allow it, or the root says
    'infeasible' (the defect this corpus was built for)."""
    _, scene = _at_depth("m01_meet_2d", 0)
    res = solve_scene(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.found and res.stats is not None and res.stats.refinements > 0


def test_fixed_horizon_bound_is_named_and_respected():
    scene, _ = _at_depth("m01_meet_2d", 4)
    # at 1 m cells the robots need 16 steps; but coarse free cells stay usable (3 steps)
    short = dataclasses.replace(scene, spec=dataclasses.replace(scene.spec, horizon=2))
    res = solve_scene(short, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.status == "infeasible"
    assert res.to_json()["bounds"] == {"max_depth": 4, "horizon": 2}
    assert "2 steps" in res.reason
    ok = dataclasses.replace(scene, spec=dataclasses.replace(scene.spec, horizon=3))
    assert solve_scene(ok, workers=1, time_limit_s=NO_DEADLINE_S).horizon == 3


def test_paper_fixed_n_reading_gives_plans_of_exactly_n_steps():
    scene, _ = _at_depth("m05_four_meet_2d", 0)
    fixed = dataclasses.replace(
        scene,
        spec=dataclasses.replace(scene.spec, horizon=5),
        planner=dataclasses.replace(scene.planner, fixed_horizon=True),
    )
    res = solve_scene(fixed, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.found and res.horizon == 5
    assert validate_plan(fixed, res.to_json()) == []


def test_sealed_room_is_infeasible_for_any_horizon_from_the_root():
    scene, _ = _at_depth("m07_sealed_room_2d", 0)
    res = solve_scene(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.status == "infeasible"
    assert res.to_json()["bounds"] == {"max_depth": 4, "horizon": None}
    assert "any number of steps" in res.reason


@pytest.mark.parametrize("flag", ["hull_first", "lazy_mixed", "fewest_open", "prune", "widen"])
def test_ablation_switches_keep_the_verdict(flag: str):
    scene, _ = _at_depth("m04_hide_from_robot_2d", 0)
    res = solve_scene(
        scene, workers=1, time_limit_s=NO_DEADLINE_S, ingredients=Ingredients(**{flag: False})
    )
    assert res.found and validate_plan(scene, res.to_json()) == []


def _refine_scene(name: str):
    return load_scene(SCENES / "refine" / f"{name}.toml")


def test_gap_narrower_than_every_coarse_cell_is_found_from_the_root():
    """A 0.6 m robot through a 1 m gap: only depth-7 cells fit, and the horizon grows past
    any guess (no spec.horizon); with pruning off, the verdict is the same."""
    scene = _refine_scene("gap_2d")
    assert scene.spec.horizon is None and scene.planner.base_depth == 0
    res = solve_scene(scene, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.found and validate_plan(scene, res.to_json()) == []
    assert res.stats is not None and res.stats.refinements > 0
    doc = res.to_json()
    cells = [step["x"] for step in doc["cells"]]
    assert scene.planner.max_depth in _depths(scene, cells)  # the gap's cells
    slow = solve_scene(
        scene, workers=1, time_limit_s=NO_DEADLINE_S, ingredients=Ingredients(prune=False)
    )
    assert slow.found and validate_plan(scene, slow.to_json()) == []


def _depths(scene, cells) -> list[int]:
    """Depth of each plan cell from its size (the world is square, cells are 16 / 2**d)."""
    size = scene.bounds.hi[0] - scene.bounds.lo[0]
    return [round(math.log2(size / (c["max"][0] - c["min"][0]))) for c in cells]


def test_gap_too_narrow_for_the_robot_is_infeasible_at_max_depth():
    """The same yard with a 0.55 m gap: no cell of any depth <= 7 grown by 0.3 m fits."""
    scene = _refine_scene("gap_2d")
    narrow = dataclasses.replace(
        scene,
        obstacles=tuple(dataclasses.replace(o, box=_narrowed(o.box)) for o in scene.obstacles),
    )
    res = solve_scene(narrow, workers=1, time_limit_s=NO_DEADLINE_S)
    assert res.status == "infeasible"
    assert res.to_json()["bounds"]["max_depth"] == 7


def _narrowed(box):
    """Close the 1 m gap (y in [7.5, 8.5]) to 0.55 m (y in [7.725, 8.275])."""
    lo, hi = list(box.lo), list(box.hi)
    if hi[1] == 7.5:
        hi[1] = 7.725
    if lo[1] == 8.5:
        lo[1] = 8.275
    return type(box).of(lo, hi)


def _rounds(scene, ingredients):
    """Solve with a spy on the SMT calls: per round, (K, guide slack, pessimistic range)."""
    calls = []
    real = smt.solve

    def spy(problem, **kw):
        out = real(problem, **kw)
        calls.append((kw["optimistic"], kw["guide_slack"], problem, out.horizon_tried))
        return out

    with mock.patch.object(solve_module.smt, "solve", spy):
        res = solve_scene(scene, workers=1, time_limit_s=NO_DEADLINE_S, ingredients=ingredients)
    rounds, guide = [], None
    for optimistic, guide_slack, problem, tried in calls:
        if optimistic:
            guide = (tried, guide_slack)
        else:
            rounds.append((*guide, (problem.min_horizon, problem.horizon)))
    return res, rounds


@pytest.mark.parametrize("widen", [True, False])
def test_guides_and_the_pessimistic_range_widen_while_k_stays(widen: bool):
    """Each round searches guides and real plans over the same K..K+wide steps; wide grows by
    slack for every earlier round in a row that found this K, and is slack without widening."""
    scene = _refine_scene("slot_3d")
    ing = Ingredients(widen=widen)
    res, rounds = _rounds(scene, ing)
    assert res.found and validate_plan(scene, res.to_json()) == [] and len(rounds) >= 3
    same, bound, grew = 0, 1, False
    for K, guide_slack, pess in rounds:
        wide = min(ing.slack * (1 + same), max(ing.slack, WIDEST)) if widen else ing.slack
        assert guide_slack == wide and pess == (K, min(scene.spec.horizon_bound, K + wide))
        grew |= wide > 2 * ing.slack
        same, bound = (same + 1 if bound == K else 1), K
    assert grew == widen  # the scene keeps one K for several rounds


def test_start_cells_are_split_to_free_cells_before_the_first_round():
    scene = _refine_scene("city_buddies_3d")
    world = World(scene)
    radii = {r.name: float(r.radius) for r in scene.robots}
    lattice = Lattice(
        world,
        radii=sorted(set(radii.values())),
        base_depth=0,
        max_depth=scene.planner.max_depth,
        mixed_depth=0,
    )
    store = LabelStore(lattice, method="fast", workers=1)
    ab = Abstraction(scene, lattice, store, formula=nnf(parse(scene.spec.formula)), hull_first=True)
    splits = ab.free_starts()
    assert splits > 0 and ab.free_starts() == 0
    points = [Box.point(r.start) for r in scene.robots]
    for r in scene.robots:
        for c in lattice.leaves_meeting(Box.point(r.start)):
            free = world.box_occupancy(lattice.box(c), radius=radii[r.name]) is Occupancy.FREE
            assert free or lattice.depth(c) == lattice.max_depth
    inner = [c.id for c in lattice if not lattice.is_leaf(c.id)]
    assert len(inner) == splits  # every split cell holds a start
    assert all(any(lattice.box(c).intersects(p) for p in points) for c in inner)
    store.close()
