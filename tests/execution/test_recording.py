"""The .rrd read back with ``rerun.chunk.RrdReader``: scene, trajectories, atoms, verdict, layout."""

from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from execution.analysis import region_roles
from execution.faults import parse_push
from execution.recording import record_run
from execution.rollout import rollout
from planner.ltl import parse
from planner.scene import load_scene
from planner.world.shapes import build_solids
from tests.paths import EXECUTION_DATA as DATA


def _read(path: Path):
    """entity path (unescaped) -> list of (is_static, record batch); plus the blueprint views."""
    reader = RrdReader(path)
    out: dict[str, list] = defaultdict(list)
    for chunk in reader.stream():
        out[chunk.entity_path.replace("\\", "")].append((chunk.is_static, chunk.to_record_batch()))
    views = []
    for store in reader.blueprints():
        for chunk in reader.stream(store=store):
            rb = chunk.to_record_batch()
            if "ViewBlueprint:class_identifier" in rb.schema.names:
                views += [v[0] for v in rb.column("ViewBlueprint:class_identifier").to_pylist()]
    return out, views


def _column(batches, name: str) -> list:
    vals = []
    for _, rb in batches:
        if name in rb.schema.names:
            vals += rb.column(name).to_pylist()
    return vals


def _times(batches) -> np.ndarray:
    t = []
    for _, rb in batches:
        if "sim_time" in rb.schema.names:
            t += rb.column("sim_time").cast("int64").to_pylist()
    return np.asarray(t, dtype=np.float64) / 1e9


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    scene = load_scene(DATA / "wall_two.toml")
    plan = json.loads((DATA / "wall_two.plan.json").read_text())
    res = rollout(
        scene, plan, seed=1, pushes=[parse_push("400:0,0,7@x", dims=3, robots=["x", "y"])]
    )
    path = tmp_path_factory.mktemp("rec") / "wall-two.rrd"
    roles = region_roles(parse(scene.spec.formula), ["R", "G"])
    assert record_run(
        path,
        scene,
        plan,
        report=res.report,
        cells=res.trajectory.cells,
        reference=res.reference,
        attitudes=res.attitudes,
        world=res.world,
        roles=roles,
    )
    return scene, res.report, path, _read(path)


def test_scene_is_static(recorded):
    scene, _, _, (ents, _) = recorded
    solids = build_solids(scene)
    for s in solids:
        batches = ents[f"/world/obstacles/{s.index}"]
        assert batches and all(static for static, _ in batches)
        pos = np.asarray(_column(batches, "Mesh3D:vertex_positions")[0])
        assert np.allclose(pos, s.vertices, atol=1e-4)
        assert len(_column(batches, "Mesh3D:triangle_indices")[0]) == len(s.faces)
    for name, colour in (("R", (214, 39, 40)), ("G", (44, 160, 44))):
        batches = ents[f"/world/regions/{name}"]
        box = scene.region(name).box
        centre = _column(batches, "Boxes3D:centers")[0][0]
        half = _column(batches, "Boxes3D:half_sizes")[0][0]
        assert np.allclose(centre, box.center) and np.allclose(half, box.size / 2)
        rgba = _column(batches, "Boxes3D:colors")[0][0]
        assert ((rgba >> 24) & 255, (rgba >> 16) & 255, (rgba >> 8) & 255) == colour
    assert len(_column(ents["/world/plan/cells"], "Boxes3D:centers")) == 5  # one row per step


def test_each_drone_trajectory_matches_the_report(recorded):
    _, rep, _, (ents, _) = recorded
    ticks = np.asarray(rep["ticks"])
    for robot in ("x", "y"):
        batches = ents[f"/world/drones/{robot}"]
        t = _times(batches)
        pos = np.asarray([row[0] for row in _column(batches, "Transform3D:translation")])
        order = np.argsort(t, kind="stable")
        assert len(t) == len(ticks) and np.allclose(t[order], ticks, atol=1e-6)
        assert np.allclose(pos[order], np.asarray(rep["trajectory"][robot]), atol=1e-4)
        assert _column(ents[f"/world/trails/{robot}"], "LineStrips3D:strips")


def test_atom_series_and_verdict(recorded):
    _, rep, _, (ents, views) = recorded
    assert rep["verdict"] == "VIOLATED" and rep["violation_tick"] == 400
    for atom, vals in rep["atoms"].items():
        batches = ents[f"/atoms/{atom}"]
        t = _times(batches)
        y = np.asarray([row[0] for row in _column(batches, "Scalars:scalars")])[np.argsort(t)]
        want = np.asarray([0.5 if v is None else float(v) for v in vals])
        assert np.array_equal(y, want)
    texts = [row[0] for row in _column(ents["/log/verdict"], "TextLog:text")]
    assert len(texts) == 1 and "VIOLATED" in texts[0] and "visible(x,R)" in texts[0]
    t = _times(ents["/log/verdict"])
    assert t[0] == pytest.approx(rep["ticks"][400])
    assert ents["/world/sight/x"] and ents["/world/sight/y"]  # lines of sight were logged
    assert {"3D", "TimeSeries", "TextLog"} <= set(views)


def test_rerun_off_writes_nothing(tmp_path, monkeypatch):
    scene = load_scene(DATA / "wall_one.toml")
    plan = json.loads((DATA / "wall_one.plan.json").read_text())
    rep = {
        "ticks": [0.0],
        "verdict": "SATISFIED",
        "trajectory": {"x": [[2, 2, 3]]},
        "atoms": {},
        "plan_step": [0],
    }
    monkeypatch.setenv("RERUN", "off")
    out = tmp_path / "off.rrd"
    assert not record_run(out, scene, plan, report=rep, cells=(), reference={}, attitudes={})
    assert not out.exists() and list(tmp_path.iterdir()) == []
