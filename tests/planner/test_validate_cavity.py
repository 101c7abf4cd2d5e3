"""``check`` re-proves OCCLUDED on its own: a certificate that claims OCCLUDED into the cavity of
a hollow mesh (a room) is rejected, whichever prover wrote it, and a true one is accepted.

The room: outer box [10, 30]^2 x [0, 16], cavity [12, 28]^2 x [2, 14]; in the cavity a partition
x in [19, 21] with a 2 cm slit at y = 20, between the robot's cell and R (free segments through
the slit are too few for sampling, so only a false solidity assumption proves OCCLUDED)."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import pytest
import trimesh

from execution.cli import main
from planner.core.geometry import Box
from planner.scene import load_scene
from planner.validate import validate_plan
from planner.visibility import Status, label_pair
from planner.world import World
from tests.planner.visibility.worlds import legacy_convex_components

CONTEXT = importlib.import_module("planner.visibility.context")  # the module, not context()

SCENE = """version = 1
name = "room"

[world]
dimensions = 3
bounds = [[0, 0, 0], [40, 40, 20]]

[spec]
formula = "G !visible(x, R)"
horizon = 1

[planner]
max_depth = 4

[[robots]]
name = "x"
start = [15, 20, 8]

[[regions]]
name = "R"
min = [{rx0}, 18, 6]
max = [{rx1}, 22, 10]

[[obstacles]]
type = "mesh"
file = "room.obj"

[[obstacles]]  # a partition in the cavity, with a 2 cm slit at y = 20
type = "box"
min = [19, 12, 2]
max = [21, 19.99, 14]

[[obstacles]]
type = "box"
min = [19, 20.01, 2]
max = [21, 28, 14]
"""
CELL = Box.of([14, 18, 6], [16, 22, 10])  # in the cavity, around the start


def _room_obj(path: Path) -> None:
    """Outer box [10, 30]^2 x [0, 16], outward; cavity [12, 28]^2 x [2, 14], inward."""
    outer = trimesh.creation.box(extents=[20, 20, 16])
    outer.apply_translation([20, 20, 8])
    cavity = trimesh.creation.box(extents=[16, 16, 12])
    cavity.apply_translation([20, 20, 8])
    cavity.invert()
    room = trimesh.util.concatenate([outer, cavity])
    assert room.is_watertight and room.is_winding_consistent and room.volume > 0
    room.export(path)


def _scene(tmp_path: Path, region_x: tuple[float, float]) -> Path:
    _room_obj(tmp_path / "room.obj")
    p = tmp_path / "room.toml"
    p.write_text(SCENE.format(rx0=region_x[0], rx1=region_x[1]))
    return p


def _plan(scene, target: Box, proof: str) -> dict:
    cell = CELL.to_json()
    start = [15.0, 20.0, 8.0]
    entry = {"robot": "x", "cell": cell, "target": "R", "target_box": target.to_json(),
             "status": "OCCLUDED", "proof": proof}  # fmt: skip
    return {
        "format": "parkrangers-plan/1",
        "scene": scene.name,
        "status": "found",
        "formula": "G !visible(x,R)",
        "horizon": 1,
        "robots": ["x"],
        "cells": [{"x": cell}, {"x": cell}],
        "waypoints": {"x": [start, start, start]},
        "certificate": [{"step": 0, **entry}, {"step": 1, **entry}],
        "stats": {},
    }


def test_check_rejects_occluded_into_a_cavity(tmp_path, monkeypatch, capsys):
    path = _scene(tmp_path, (24, 26))  # R in the same cavity, seen through the slit
    scene = load_scene(path)
    region = scene.regions[0].box
    w = World(scene)
    assert not w.segment_blocked([15, 20, 8], region.center)  # hand-computed: through the slit
    # the flawed rule (the room's outer shell as a solid piece) "proves" OCCLUDED
    monkeypatch.setattr(CONTEXT, "convex_components", legacy_convex_components)
    for method in ("fast", "paper"):
        lab = label_pair(World(scene), CELL, region, method=method)
        assert lab.status is Status.OCCLUDED, (method, lab)
        plan = _plan(scene, region, lab.proof)
        reasons = validate_plan(scene, plan)
        assert any("does not re-verify" in r for r in reasons), reasons
    plan_file = tmp_path / "plan.json"
    plan_file.write_text(json.dumps(_plan(scene, region, "convex-occluder")))
    assert main(["check", str(path), str(plan_file)]) == 1
    out = capsys.readouterr().out
    assert out.startswith("invalid") and "OCCLUDED label of x -> R" in out, out


def test_check_accepts_occluded_through_the_walls(tmp_path):
    path = _scene(tmp_path, (34, 36))  # R outside the room: the walls hide it
    scene = load_scene(path)
    region = scene.regions[0].box
    lab = label_pair(World(scene), CELL, region)
    assert lab.status is Status.OCCLUDED, lab
    assert validate_plan(scene, _plan(scene, region, lab.proof)) == []


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_planner_no_longer_hides_in_plain_sight(tmp_path, method):
    """R is seen from the start through the slit, so "never seen" fails at step 0."""
    from planner.solve import solve_scene

    scene = load_scene(_scene(tmp_path, (24, 26)))
    res = solve_scene(scene, method=method, workers=1, time_limit_s=120)
    assert res.status in ("infeasible", "budget_exhausted"), res.status
