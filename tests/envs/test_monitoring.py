"""Run-time atoms against independent truth: closed-form geometry of the walled scene and
dense exact segment checks from ``planner.world``."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import envs
from envs.monitoring import AtomMonitor, in_region
from planner.core.geometry import Box
from planner.ltl import atoms, parse
from planner.scene import load_scene
from planner.world import World
from tests.envs.scenes import REPO, real_scene, wall_scene

WALL_TOP = 4.0  # the low wall of the sampled test: every case occurs


def _wall_free(p, c) -> bool:
    """Closed-form: the segment p->c misses the wall x in [8, 10], z <= WALL_TOP (full y)."""
    p, c = np.asarray(p, float), np.asarray(c, float)
    lo, hi = sorted((p[0], c[0]))
    if hi < 8.0 or lo > 10.0:
        return True
    zs = []
    for x in (max(lo, 8.0), min(hi, 10.0)):
        t = 0.0 if c[0] == p[0] else (x - p[0]) / (c[0] - p[0])
        zs.append(p[2] + t * (c[2] - p[2]))
    return bool(min(zs) > WALL_TOP)


def _wall_truth(p, box: Box) -> bool | None:
    """FULL / OCCLUDED / PARTIAL of a point vs a box behind the wall: both the free and the
    blocked target sets are convex here, so the corners decide."""
    free = [_wall_free(p, c) for c in box.corners()]
    return True if all(free) else False if not any(free) else None


def _dense(world: World, p, box: Box, n: int = 5) -> tuple[bool, bool]:
    """(some segment free, some segment blocked) over an n^3 grid of the box plus 100 random
    points, by the exact ``World.segment_blocked``."""
    axes = [np.linspace(a, b, n) for a, b in zip(box.lo, box.hi)]
    grid = np.stack(np.meshgrid(*axes), -1).reshape(-1, len(axes))
    rand = box.lo_arr + np.random.default_rng(0).random((100, len(axes))) * box.size
    hits = [world.segment_blocked(p, q) for q in np.concatenate([grid, rand])]
    return (not all(hits)), any(hits)


def test_a_position_fully_seeing_reads_true_and_a_hidden_one_false():
    scene = wall_scene()  # 8 m wall
    world = World(scene)
    mon = AtomMonitor(world, atoms(parse(scene.spec.formula)), seed=0)
    pos = {"x": np.array([3.0, 3.0, 3.0]), "y": np.array([13.0, 10.0, 3.0])}
    vals = mon.evaluate(pos)
    assert vals == {"visible(x,G)": True, "visible(x,R)": False, "visible(x,y)": False}
    assert _dense(world, pos["x"], scene.region("G").box) == (True, False)
    assert _dense(world, pos["x"], scene.region("R").box) == (False, True)
    assert world.hull_free(Box.point(pos["x"]), scene.region("G").box)


def test_atoms_match_closed_form_geometry_at_sampled_positions():
    scene = wall_scene(
        "F (visible(x,R) & visible(x,G) & visible(x,y) & in(x,R))", wall_top=WALL_TOP
    )
    world = World(scene)
    mon = AtomMonitor(world, atoms(parse(scene.spec.formula)), seed=1)
    rng = np.random.default_rng(2)
    seen = {True: 0, False: 0, None: 0}
    for _ in range(150):
        x = rng.uniform((0, 0, 0), (20, 20, 10))
        y = rng.uniform((0, 0, 0), (20, 20, 10))
        if 8 <= x[0] <= 10 and x[2] <= WALL_TOP or 8 <= y[0] <= 10 and y[2] <= WALL_TOP:
            continue  # inside the wall
        vals = mon.evaluate({"x": x, "y": y})
        for region in ("R", "G"):
            truth = _wall_truth(x, scene.region(region).box)
            got = vals[f"visible(x,{region})"]
            seen[truth] += 1
            if truth is None:
                assert got in (None, False)  # False only when every sampled ray missed the gap
            else:
                assert got is truth, (x, region)
        assert vals["visible(x,y)"] is _wall_free(x, y)
        assert vals["in(x,R)"] is in_region(x, scene.region("R").box)
    assert min(seen.values()) >= 10  # every case was exercised


def test_in_region_is_three_valued_on_the_boundary():
    box = Box.of((0, 0, 0), (1, 1, 1))
    assert in_region((0.5, 0.5, 0.5), box) is True
    assert in_region((1.5, 0.5, 0.5), box) is False
    assert in_region((1.0, 0.5, 0.5), box) is None
    assert in_region((1.0 + 1e-6, 0.5, 0.5), box) is False


def _scene_files() -> list[Path]:
    data = sorted((REPO / "tests" / "data" / "scenes").glob("*.toml"))
    return data + [REPO / "scenes" / n for n in ("wildlife_count.toml", "industrial_survey.toml")]


@pytest.mark.parametrize("path", _scene_files(), ids=lambda p: p.name)
def test_batched_exact_segments_equal_world_segment_blocked(path):
    if not path.is_file():
        pytest.skip(f"{path.name} is not in the checkout yet")
    scene = load_scene(path)
    world = World(scene)
    rng = np.random.default_rng(3)
    lo, hi = scene.bounds.lo_arr, scene.bounds.hi_arr
    P = lo + rng.random((300, scene.dimensions)) * (hi - lo)
    Q = lo + rng.random((300, scene.dimensions)) * (hi - lo)
    Q[:100] = P[:100] + rng.normal(0, 1.0, (100, scene.dimensions))  # short segments too
    want = np.array([world.segment_blocked(p, q) for p, q in zip(P, Q)])
    np.testing.assert_array_equal(world.segments_blocked_exact(P, Q), want)
    assert 0 < want.sum() < len(want)


def test_wildlife_monitor_agrees_with_dense_exact_checks():
    scene = load_scene(real_scene("wildlife_count.toml"))
    env = envs.parallel_env(scene)
    env.reset(seed=0)
    world = env.world
    rng = np.random.default_rng(4)
    lo, hi = scene.bounds.lo_arr, scene.bounds.hi_arr
    count = {True: 0, False: 0, None: 0}
    for _ in range(40):
        p = lo + rng.random(3) * (hi - lo)
        if world.contains(p[None])[0]:
            continue
        vals = env.atom_monitor.evaluate({"x": p})
        for region in ("R", "G"):
            box = scene.region(region).box
            free = _dense_free_fraction(world, p, box)
            got = vals[f"visible(x,{region})"]
            count[got] += 1
            if free == 1.0:  # every dense segment free: fully seeing reads True
                assert got is True
            if free == 0.0:  # every dense segment blocked: fully hidden reads False
                assert got is False
            if got is True:  # proven: no segment may be blocked
                assert free == 1.0
            if got is False:  # sampled judgement: any free part is tiny
                assert free < 0.05
    assert min(count.values()) >= 3


def _dense_free_fraction(world: World, p, box: Box) -> float:
    axes = [np.linspace(a, b, 4) for a, b in zip(box.lo, box.hi)]
    grid = np.stack(np.meshgrid(*axes), -1).reshape(-1, len(axes))
    rand = box.lo_arr + np.random.default_rng(0).random((100, len(axes))) * box.size
    hits = [world.segment_blocked(p, q) for q in np.concatenate([grid, rand])]
    return 1.0 - float(np.mean(hits))


def test_env_ticks_feed_the_monitor():
    env = envs.parallel_env(
        wall_scene("G !visible(x,R) & F visible(x,G)", robots=(("x", (12.0, 4.0, 3.0)),))
    )
    _, infos = env.reset(seed=0)
    # x starts east of the wall, in plain view of R: the G !visible(x,R) part fails at tick 0
    assert infos["x"]["atoms"]["visible(x,R)"] is True
    assert env.monitor.verdict.value == "VIOLATED"
    _, rew, _, _, infos = env.step({"x": np.zeros(3, np.float32)})
    assert rew["x"] == -1.0 and infos["x"]["tick"] == 1 and env.monitor.ticks == 2
    _, rew, _, _, _ = env.step({"x": np.zeros(3, np.float32)})
    assert rew["x"] == 0.0  # paid once


@pytest.mark.parametrize("name", ["wildlife_count.toml", "industrial_survey.toml"])
def test_remembered_proofs_agree_with_fresh_evaluations_along_a_flight(name):
    scene = load_scene(real_scene(name))
    world = World(scene)
    found = atoms(parse(scene.spec.formula))
    mon = AtomMonitor(world, found, seed=5)
    other = AtomMonitor(world, found, seed=0)
    # hops between random positions, each followed by slow 5 cm steps: the remembered
    # occluders, free boxes and witnesses are reused, re-checked and replaced
    rng = np.random.default_rng(6)
    lo, hi = scene.bounds.lo_arr, scene.bounds.hi_arr
    path = []
    for _ in range(8 if len(found) < 10 else 3):
        p = lo + rng.random(3) * (hi - lo)
        d = rng.normal(size=3)
        path += [p + 0.05 * k * d / np.linalg.norm(d) for k in range(6)]
    agreed = {True: 0, False: 0, None: 0}
    for k, p in enumerate(path):
        if world.contains(p[None])[0]:
            continue
        pos = {r.name: p for r in scene.robots}
        memo = mon.evaluate(pos)
        other.reset(100 + k)  # forgets every remembered proof
        fresh = other.evaluate(pos)
        for text, v in memo.items():
            if v is True or fresh[text] is True:
                assert v is fresh[text], (k, text)  # both proven FULL, or neither
            if v is False:
                assert fresh[text] is False, (k, text)  # remembered occluder: proven hidden
            agreed[v] += 1
    assert agreed[True] and (agreed[False] or name.startswith("industrial"))


def test_box_proofs_agree_with_closed_form_truth_along_slow_walks():
    """The hidden and witness boxes (a whole box around the drone proven hidden from R, or
    proven to keep one free and one blocked witness) give the closed-form value."""
    scene = wall_scene(wall_top=WALL_TOP)
    world = World(scene)
    mon = AtomMonitor(world, atoms(parse("F visible(x,R)")), seed=1)
    box = scene.region("R").box
    rng = np.random.default_rng(2)
    used = {"hidden_box": 0, "witness_box": 0}
    for start in ([6.0, 4.0, 3.0], [5.0, 10.0, 5.5], [7.0, 3.0, 6.5], [4.0, 15.0, 8.0]):
        p = np.array(start)
        for _ in range(120):
            p = np.clip(p + 0.03 * rng.normal(size=3), [0.5, 0.5, 0.5], [7.5, 19.5, 9.5])
            got = mon.evaluate({"x": p})["visible(x,R)"]
            memo = mon._memo[("x", "R")]
            truth = _wall_truth(p, box)
            if got is True:
                assert truth is True, p
            for kind, value in (("hidden_box", False), ("witness_box", None)):
                lo, hi = memo.get(kind, ([np.inf] * 3, [-np.inf] * 3))
                if np.all(p >= lo) and np.all(p <= hi):
                    used[kind] += 1
                    assert got is value and truth is value, (kind, p, truth)
    assert used["hidden_box"] >= 20 and used["witness_box"] >= 20, used
