"""SceneBuilder, scene_to_dict and save_scene: built scenes validate; saved scenes load back equal."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.errors import SceneError
from planner.scene import load_scene
from planner.scene.build import SceneBuilder, save_scene
from tests.paths import DATA, SCENES


def _same(a, b) -> None:
    assert (a.name, a.description, a.dimensions, a.bounds) == (b.name, b.description, b.dimensions, b.bounds)
    assert a.spec == b.spec and a.planner == b.planner
    assert a.robots == b.robots and a.regions == b.regions
    assert len(a.obstacles) == len(b.obstacles)
    for p, q in zip(a.obstacles, b.obstacles):
        assert p.kind == q.kind
        if p.kind == "heightmap":
            assert p.footprint == q.footprint and np.array_equal(p.heights, q.heights)
        elif p.kind == "mesh":
            assert np.array_equal(p.vertices, q.vertices) and np.array_equal(p.faces, q.faces)
        else:
            assert p == q


@pytest.mark.parametrize(
    "path",
    [DATA / "scenes" / n for n in ("png_terrain.toml", "mesh_rock.toml", "turbine.toml", "wall_2d.toml")]
    + [SCENES / "wildlife_count.toml"],
    ids=lambda p: p.name,
)
def test_save_scene_round_trips_through_load_scene(tmp_path, path):
    scene = load_scene(path)
    out = tmp_path / "sub" / "copy.toml"
    out.parent.mkdir()
    save_scene(scene, out)
    _same(scene, load_scene(out))


def test_builder_builds_validates_and_saves(tmp_path):
    rng = np.random.default_rng(3)
    heights = rng.uniform(0.0, 2.0, size=(6, 5))
    np.save(tmp_path / "h.npy", heights)
    b = SceneBuilder("built", bounds=([0, 0, 0], [40, 40, 30]), description="in code", base_dir=tmp_path)
    b.robot("x", start=[2, 2, 20], radius=0.2).region("R", [30, 30, 5], [34, 34, 8])
    b.box([10, 10, 0], [12, 30, 15]).heightmap(min=[0, 0], max=[40, 40], file="h.npy")
    b.turbine([20, 5, 0], hub_height=14, rotor_radius=5, yaw_deg=30).formula("F visible(x, R)", horizon=6)
    scene = b.build()
    assert scene.obstacles[1].source == "h.npy" and np.array_equal(scene.obstacles[1].heights, heights)
    assert scene.obstacles[2].yaw_deg == 30 and scene.spec.horizon == 6
    (tmp_path / "out").mkdir()
    save_scene(scene, tmp_path / "out" / "built.toml", base_dir=tmp_path)
    _same(scene, load_scene(tmp_path / "out" / "built.toml"))
    assert "file = \"../h.npy\"" in (tmp_path / "out" / "built.toml").read_text()
    _same(scene, b.save(tmp_path / "b.toml"))
    _same(scene, load_scene(tmp_path / "b.toml"))
    b.robot("y", start=[11, 20, 5])  # inside the box
    with pytest.raises(SceneError, match=r"robots\[1\]\.start: robot y .* touches an obstacle"):
        b.build()
