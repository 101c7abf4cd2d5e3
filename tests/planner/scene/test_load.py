"""Scene loading and validation (planner.scene): values, conventions, assets, strictness."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from PIL import Image

from planner.core.errors import InputError, SceneError, SpecSyntaxError
from planner.core.geometry import Box
from planner.scene import (
    BoxObstacle,
    HeightmapObstacle,
    MeshObstacle,
    PlannerOptions,
    TurbineObstacle,
    load_scene,
    scene_from_dict,
)
from tests.paths import REPO

DATA = REPO / "tests" / "data" / "scenes"
ALL_SCENES = sorted((REPO / "scenes").glob("*.toml")) + sorted(DATA.glob("*.toml"))


def doc3d() -> dict:
    """A small valid 3D document (the shape tomllib returns)."""
    return {
        "version": 1,
        "name": "t",
        "world": {"dimensions": 3, "bounds": [[0, 0, 0], [16, 16, 8]]},
        "spec": {"formula": "G !visible(x, R) & F visible(x, G)", "horizon": 4},
        "robots": [{"name": "x", "start": [2, 2, 3], "radius": 0.2}],
        "regions": [
            {"name": "R", "min": [11, 2, 0], "max": [15, 6, 2]},
            {"name": "G", "min": [2, 12, 0], "max": [4, 14, 1.5]},
        ],
        "obstacles": [{"type": "box", "min": [7.5, -1, -1], "max": [8.5, 17, 9]}],
    }


def field_of(doc: dict, **kw) -> str:
    with pytest.raises(SceneError) as info:
        scene_from_dict(doc, path="mem.toml", **kw)
    assert info.value.file == "mem.toml"
    return info.value.field


@pytest.mark.parametrize("path", ALL_SCENES, ids=lambda p: p.name)
def test_every_shipped_scene_loads(path: Path) -> None:
    scene = load_scene(path)
    assert scene.path == str(path)
    assert scene.robots and scene.spec.horizon_bound >= 1
    for r in scene.robots:
        assert len(r.start) == scene.dimensions and scene.bounds.contains_point(r.start)
    for g in scene.regions:
        assert scene.bounds.contains_box(g.box)


def test_values_are_read_as_written() -> None:
    s = scene_from_dict(doc3d(), path="mem.toml")
    assert (s.name, s.dimensions, s.path, s.description) == ("t", 3, "mem.toml", "")
    assert s.bounds == Box((0.0, 0.0, 0.0), (16.0, 16.0, 8.0))
    assert s.robot("x").start == (2.0, 2.0, 3.0) and s.robot("x").radius == 0.2
    assert s.region("G").box == Box((2.0, 12.0, 0.0), (4.0, 14.0, 1.5))
    assert s.obstacles == (BoxObstacle(index=0, box=Box((7.5, -1.0, -1.0), (8.5, 17.0, 9.0))),)
    assert s.planner == PlannerOptions()  # every [planner] field has a default
    assert s.obstacle_counts() == {"box": 1}


def test_defaults_and_planner_options() -> None:
    d = doc3d()
    del d["robots"][0]["radius"], d["regions"], d["obstacles"]
    d["spec"]["formula"] = "F visible(x, x)"
    d["planner"] = {
        "method": "paper",
        "encoding": "paper",
        "max_depth": 2,
        "workers": 3,
        "time_limit_s": 1.5,
    }
    s = scene_from_dict(d)
    assert s.robots[0].radius == 0.0 and s.regions == () and s.obstacles == ()
    assert s.planner == PlannerOptions(
        method="paper", encoding="paper", max_depth=2, base_depth=0, time_limit_s=1.5, workers=3
    )


@pytest.mark.parametrize(
    ("mutate", "field"),
    [
        (lambda d: d["robots"][0].update(radius=True), "robots[0].radius"),
        (lambda d: d["robots"][0].update(start=[2, 2, math.nan]), "robots[0].start[2]"),
        (lambda d: d["robots"][0].update(start=[2, 2, math.inf]), "robots[0].start[2]"),
        (lambda d: d["world"].update(dimensions=True), "world.dimensions"),
        (lambda d: d["world"].update(dimensions=3.0), "world.dimensions"),
        (lambda d: d["spec"].update(horizon=True), "spec.horizon"),
        (lambda d: d["regions"][0].update(min=[11, 2]), "regions[0].min"),
        (lambda d: d["regions"][0].update(max=[15, 2, 2]), "regions[0].max"),
        (lambda d: d["regions"][1].update(name="R"), "regions[1].name"),
        (lambda d: d["regions"][0].update(name="x"), "regions[0].name"),
        (lambda d: d["regions"][0].update(name="a b"), "regions[0].name"),
        (lambda d: d["regions"][0].update(name="-bad"), "regions[0].name"),
        (lambda d: d.update(name="wild_life"), "name"),
        (lambda d: d.update(description=3), "description"),
        (lambda d: d.update(planner={"max_depth": 0}), "planner.max_depth"),
        (lambda d: d.update(planner={"max_depth": 12, "base_depth": 13}), "planner.base_depth"),
        (lambda d: d.update(planner={"encoding": "cnf"}), "planner.encoding"),
        (lambda d: d.update(planner={"time_limit_s": -1}), "planner.time_limit_s"),
        (lambda d: d.update(planner={"workers": 1.0}), "planner.workers"),
        (lambda d: d.update(planner={"speed": 1}), "planner.speed"),
        (lambda d: d.update(planner={"executor": "spark"}), "planner.executor"),
        (lambda d: d.update(planner={"executor": 1}), "planner.executor"),
        (lambda d: d.update(planner={"ray_address": "10.0.0.1:6379"}), "planner.ray_address"),
        (lambda d: d.update(planner={"executor": "ray", "ray_address": "a b"}), "planner.ray_address"),
        (lambda d: d["obstacles"].append({"type": "box", "min": [1, 1, 1]}), "obstacles[1].max"),
        (
            lambda d: d["obstacles"].append({"min": [1, 1, 1], "max": [2, 2, 2]}),
            "obstacles[1].type",
        ),
        (lambda d: d["obstacles"].append("box"), "obstacles[1]"),
        (lambda d: d["robots"][0].update(start=[0, 0, 8.01]), "robots[0].start"),
        (lambda d: d["regions"][0].update(min=[11, 2, -0.5]), "regions[0]"),
        (lambda d: d["world"].update(bounds=[[0, 0, 0]]), "world.bounds"),
        (lambda d: d["world"].update(bounds=[[0, 0, 0], [16, 16, 8], [1, 1, 1]]), "world.bounds"),
        (lambda d: d["world"].update(extra=1), "world.extra"),
        (lambda d: d["spec"].update(formula="   "), "spec.formula"),
        (lambda d: d["spec"].update(horizon=129), "spec.horizon"),
    ],
)
def test_strict_validation_names_the_field(mutate, field: str) -> None:
    d = doc3d()
    mutate(d)
    assert field_of(d) == field


def test_message_carries_file_field_and_value() -> None:
    d = doc3d()
    d["obstacles"] = [{"type": "box", "min": [1, 1, 0], "max": [1, 1, 0]}]
    with pytest.raises(SceneError) as info:
        scene_from_dict(d, path="scenes/x.toml")
    assert str(info.value) == (
        "scenes/x.toml: obstacles[0].max: must exceed min [1, 1, 0] in every coordinate, "
        "got [1, 1, 0]"
    )
    assert isinstance(info.value, ValueError)


def test_formula_errors_are_spec_syntax_errors_with_column() -> None:
    d = doc3d()
    d["spec"]["formula"] = "G !visible(x, R) & F visible(x, Nope)"
    with pytest.raises(SpecSyntaxError) as info:
        scene_from_dict(d, path="s.toml")
    err = info.value
    assert (err.file, err.field) == ("s.toml", "spec.formula")
    assert err.formula == d["spec"]["formula"]
    assert err.formula[err.column :].startswith("visible(x, Nope)")
    d["spec"]["formula"] = "G !visible(x, R) &"
    with pytest.raises(SpecSyntaxError) as info:
        scene_from_dict(d, path="s.toml")
    assert info.value.field == "spec.formula" and info.value.column == len("G !visible(x, R) &")


def test_start_inside_obstacle_respects_radius() -> None:
    d = doc3d()
    d["robots"][0].update(start=[7.35, 2, 3], radius=0.1)  # 0.15 m from the wall: free
    scene_from_dict(d)
    d["robots"][0].update(radius=0.2)  # now the grown point reaches into the wall
    assert field_of(d) == "robots[0].start"
    d["robots"][0].update(start=[8.0, 2, 3], radius=0.0)  # inside
    assert field_of(d) == "robots[0].start"


# -- heightmaps ------------------------------------------------------------------------------


def hm_doc(**hm) -> dict:
    d = doc3d()
    d["obstacles"] = [{"type": "heightmap", "min": [0, 0], "max": [16, 16], **hm}]
    d["robots"][0]["start"] = [2, 2, 6]
    return d


def test_inline_heights_keep_rows_along_y() -> None:
    heights = [[0.0, 0.5, 1.0], [1.5, 2.0, 2.5]]  # row j at y_j, column i at x_i
    s = scene_from_dict(hm_doc(heights=heights))
    (hm,) = s.obstacles
    assert isinstance(hm, HeightmapObstacle) and hm.source == ""
    assert hm.footprint == Box((0.0, 0.0), (16.0, 16.0))
    assert hm.heights.dtype == np.float64 and hm.heights.tolist() == heights
    assert not hm.heights.flags.writeable


@pytest.mark.parametrize("mode", ["L", "I;16"])
def test_png_top_row_is_max_y_and_scales_to_height_max(tmp_path: Path, mode: str) -> None:
    maxval = 255 if mode == "L" else 65535
    dtype = np.uint8 if mode == "L" else np.uint16
    quarter = maxval // 4
    img = np.array([[maxval, 0, 0], [0, 0, quarter]], dtype=dtype)  # image top row: max y
    Image.fromarray(img).save(tmp_path / "t.png")
    s = scene_from_dict(hm_doc(file="t.png", height_max=4.0), base_dir=tmp_path)
    (hm,) = s.obstacles
    assert hm.source == "t.png" and hm.heights.shape == (2, 3)
    assert hm.heights[1, 0] == pytest.approx(4.0)  # image top-left = (min x, max y)
    assert hm.heights[0, 2] == pytest.approx(
        4.0 * quarter / maxval
    )  # bottom-right = (max x, min y)
    assert hm.heights[0, 0] == 0.0 and hm.heights[1, 2] == 0.0


def test_png_paths_are_relative_to_the_scene_file(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    Image.fromarray(np.zeros((2, 2), np.uint8)).save(tmp_path / "sub" / "flat.png")
    text = (DATA / "png_terrain.toml").read_text().replace("assets/ridge16.png", "sub/flat.png")
    (tmp_path / "scene.toml").write_text(text)
    (hm,) = load_scene(tmp_path / "scene.toml").obstacles
    assert np.all(hm.heights == 0.0)


def test_heights_below_world_floor_are_rejected() -> None:
    assert field_of(hm_doc(heights=[[0, -1], [0, 0]])) == "obstacles[0].heights"


# -- meshes ----------------------------------------------------------------------------------


def mesh_doc(file: str, **kw) -> dict:
    d = doc3d()
    d["obstacles"] = [{"type": "mesh", "file": file, **kw}]
    return d


def test_mesh_is_scaled_then_translated(tmp_path: Path) -> None:
    s = scene_from_dict(mesh_doc("assets/rock.obj", scale=2.0, translate=[8, 8, 3]), base_dir=DATA)
    (m,) = s.obstacles
    assert isinstance(m, MeshObstacle) and m.file == "assets/rock.obj"
    assert m.vertices.min(axis=0).tolist() == [6.0, 6.0, 1.0]
    assert m.vertices.max(axis=0).tolist() == [10.0, 10.0, 5.0]
    assert m.faces.shape == (8, 3) and m.faces.dtype == np.int64


def test_stl_soup_is_merged_and_inverted_winding_fixed(tmp_path: Path) -> None:
    import trimesh

    box = trimesh.creation.box(extents=[2, 2, 2])
    box.invert()  # inward normals
    box.export(tmp_path / "inv.stl")  # STL: a triangle soup, 36 unshared vertices
    s = scene_from_dict(mesh_doc("inv.stl", translate=[12, 12, 4]), base_dir=tmp_path)
    (m,) = s.obstacles
    assert len(m.vertices) == 8 and len(m.faces) == 12
    mesh = trimesh.Trimesh(m.vertices, m.faces, process=False)
    assert mesh.is_watertight and mesh.volume == pytest.approx(8.0)


def test_glb_scene_loads_as_one_mesh(tmp_path: Path) -> None:
    import trimesh

    trimesh.Scene([trimesh.creation.box(extents=[1, 1, 1])]).export(tmp_path / "b.glb")
    (m,) = scene_from_dict(mesh_doc("b.glb", translate=[12, 12, 4]), base_dir=tmp_path).obstacles
    assert len(m.faces) == 12


# -- turbines and 2D -------------------------------------------------------------------------


def test_turbine_fields_and_defaults() -> None:
    d = doc3d()
    d["obstacles"] = [
        {
            "type": "turbine",
            "position": [12, 12, 0],
            "hub_height": 6,
            "rotor_radius": 3,
            "yaw_deg": 90,
        }
    ]
    d["world"]["bounds"] = [[0, 0, 0], [16, 16, 16]]
    (t,) = scene_from_dict(d).obstacles
    assert t == TurbineObstacle(
        index=0, position=(12.0, 12.0, 0.0), hub_height=6.0, rotor_radius=3.0, yaw_deg=90.0
    )
    assert (t.tower_radius, t.blade_width, t.blade_thickness, t.rotor_deg) == (1.0, 1.0, 0.4, 0)
    d["obstacles"][0]["blade_width"] = 0
    assert field_of(d) == "obstacles[0].blade_width"


def test_2d_scene_uses_pairs_and_only_boxes() -> None:
    s = load_scene(DATA / "wall_2d.toml")
    assert s.dimensions == 2 and s.robots[0].start == (2.0, 2.0)
    assert all(isinstance(o, BoxObstacle) and o.box.dims == 2 for o in s.obstacles)
    d = tomllib.loads((DATA / "wall_2d.toml").read_text())
    d["obstacles"].append({"type": "turbine", "position": [1, 1, 0]})
    assert field_of(d) == "obstacles[1].type"


# -- files -----------------------------------------------------------------------------------


def test_unreadable_file_and_toml_syntax(tmp_path: Path) -> None:
    with pytest.raises(SceneError) as info:
        load_scene(tmp_path / "missing.toml")
    assert info.value.file.endswith("missing.toml") and "cannot read" in info.value.what
    bad = tmp_path / "bad.toml"
    bad.write_text('version = 1\nname = "a"\nname = "b"\n')
    with pytest.raises(SceneError) as info:
        load_scene(bad)
    assert info.value.field == "line 3"


def test_load_scene_equals_scene_from_dict_of_the_parsed_file() -> None:
    path = REPO / "scenes" / "wildlife_count.toml"
    a = load_scene(path)
    b = scene_from_dict(tomllib.loads(path.read_text()), path=str(path))
    assert (a.bounds, a.robots, a.regions, a.spec, a.planner) == (
        b.bounds,
        b.robots,
        b.regions,
        b.spec,
        b.planner,
    )


_VALUES = st.one_of(
    st.booleans(),
    st.integers(-3, 20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=4),
    st.lists(st.integers(-2, 20), max_size=4),
    st.just({}),
    st.lists(st.lists(st.floats(-1, 20), max_size=3), max_size=3),
)


def _paths(d, prefix=()):
    if isinstance(d, dict):
        for k, v in d.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


_ALL_PATHS = list(_paths(doc3d()))


@given(st.lists(st.tuples(st.sampled_from(_ALL_PATHS), _VALUES), min_size=1, max_size=3))
def test_any_mutation_gives_a_scene_or_an_input_error(edits) -> None:
    d = copy.deepcopy(doc3d())
    for path, value in edits:
        node = d
        try:
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = value
        except (KeyError, IndexError, TypeError):
            continue
    try:
        scene_from_dict(d, path="fuzz.toml")
    except InputError as exc:
        assert exc.file == "fuzz.toml" and "\n" not in exc.one_line()
