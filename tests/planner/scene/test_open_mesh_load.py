"""The mesh key ``closed``: open meshes load as they are; closed ones keep today's rules."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.errors import SceneError
from planner.scene import MeshObstacle, load_scene
from planner.world import World
from tests.paths import DATA


def _scene(tmp_path, mesh_lines: str) -> str:
    src = (DATA / "bad_scenes" / "mesh_open.toml").read_text()
    src = src.replace('file = "assets/open_box.obj"', mesh_lines)
    (tmp_path / "assets").mkdir()
    for name in ("open_box.obj", "closed_box.obj"):
        (tmp_path / "assets" / name).write_bytes(
            (DATA / "bad_scenes" / "assets" / name).read_bytes()
        )
    path = tmp_path / "s.toml"
    path.write_text(src)
    return str(path)


def test_an_open_mesh_loads_as_its_triangles(tmp_path):
    sc = load_scene(_scene(tmp_path, 'file = "assets/open_box.obj"\nclosed = false'))
    m = sc.obstacles[1]
    assert isinstance(m, MeshObstacle) and m.closed is False
    assert m.faces.shape == (10, 3) and len(m.vertices) == 8  # the box without its top
    np.testing.assert_allclose(m.vertices.min(axis=0), [12, 12, 4])
    w = World(sc)
    assert w.solids[1].surface and not w.solids[1].pieces
    assert not w.contains(np.array([[12.5, 12.5, 4.5]]))[0]  # inside the open box: free
    assert w.contains(np.array([[12.5, 12.5, 4.0]]))[0]  # on its bottom face


def test_closed_stays_the_default_and_a_closed_mesh_may_say_so(tmp_path):
    sc = load_scene(_scene(tmp_path, 'file = "assets/closed_box.obj"\nclosed = true'))
    assert sc.obstacles[1].closed is True
    w = World(sc)
    assert not w.solids[1].surface and w.contains(np.array([[12.5, 12.5, 4.5]]))[0]


def test_an_open_file_without_closed_false_names_the_way_out(tmp_path):
    with pytest.raises(SceneError, match=r"obstacles\[1\]\.file: .*set closed = false"):
        load_scene(_scene(tmp_path, 'file = "assets/open_box.obj"'))
