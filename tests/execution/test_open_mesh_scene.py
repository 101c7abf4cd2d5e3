"""An open-mesh scene (``closed = false``) end to end: validate, plan, check, fly; the panel is
collision geometry in PyBullet and the monitor's rays see it."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import envs
from envs.monitoring import AtomMonitor
from execution.cli import main
from planner.core.model import Robot
from planner.ltl import atoms, parse
from planner.scene import load_scene
from planner.world import World
from tests.paths import DATA

SCENE = str(DATA / "scenes" / "open_mesh.toml")


@pytest.mark.slow  # ~11 s: plan, check and a 3 s flight (the acceptance's end-to-end case)
def test_open_mesh_scene_validates_plans_checks_and_flies(tmp_path, capsys):
    assert main(["validate", SCENE]) == 0
    plan = tmp_path / "p.json"
    assert main(["plan", SCENE, "--out", str(plan)]) == 0
    doc = json.loads(plan.read_text())
    assert doc["status"] == "found"
    hidden = [c for c in doc["certificate"] if c["target"] == "R"]
    assert hidden and all(c["status"] == "OCCLUDED" for c in hidden)  # by the open panel
    assert main(["check", SCENE, str(plan)]) == 0
    rep = tmp_path / "r.json"
    rc = main(["run", SCENE, "--plan", str(plan), "--report", str(rep), "--record",
               str(tmp_path / "r.rrd")])  # fmt: skip
    out = capsys.readouterr().out
    assert rc == 0 and "verdict: SATISFIED" in out
    report = json.loads(rep.read_text())
    assert report["verdict"] == "SATISFIED" and report["collisions"] == []


def test_the_open_panel_stops_a_drone_and_hides_r_from_the_monitor():
    scene = load_scene(SCENE)
    scene = dataclasses.replace(scene, robots=(Robot(name="x", start=(6.0, 12.0, 4.0)),))
    env = envs.parallel_env(scene)
    env.reset(seed=0)
    cmd = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    for _ in range(10 * env.config.control_hz):
        _, _, term, trunc, infos = env.step({"x": cmd})
        if term.get("x"):
            break
    assert term["x"] and infos["x"]["collision"] == "obstacle 0"
    assert 7.85 < env.positions()["x"][0] < 8.0  # the rotor disc touches the panel x = 8
    world = World(scene)
    mon = AtomMonitor(world, atoms(parse(scene.spec.formula)), seed=0)
    vals = mon.evaluate({"x": np.array([6.0, 8.0, 3.0])})
    assert vals["visible(x,R)"] is False  # every ray to R crosses the zero-thickness panel
    vals = mon.evaluate({"x": np.array([10.0, 8.0, 3.0])})
    assert vals["visible(x,R)"] is True  # on R's side of the panel
