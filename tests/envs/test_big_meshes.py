"""Large surfaces in PyBullet: split into bodies of at most MESH_CHUNK triangles, same surface."""

from __future__ import annotations

import numpy as np
import pybullet as p

import envs.world_bodies as wb
from planner.scene import load_scene
from planner.world import World
from tests.paths import DATA


def test_chunked_terrain_has_the_planners_surface(monkeypatch):
    scene = load_scene(DATA / "scenes" / "png_terrain.toml")
    world = World(scene)
    (hf,) = world.heightfields
    monkeypatch.setattr(wb, "MESH_CHUNK", 20)  # 9 x 9 grid: 128 top triangles -> many bodies
    client = p.connect(p.DIRECT)
    try:
        bodies = wb.build_bodies(client, world.solids, visual=False)
        n_faces = len(world.solids[0].faces)
        assert len(bodies) == -(-n_faces // 20)
        rng = np.random.default_rng(7)
        xy = rng.uniform(0.05, 15.95, size=(300, 2))
        top = np.column_stack([xy, np.full(300, 7.0)])
        low = np.column_stack([xy, np.full(300, -0.5)])
        hits = p.rayTestBatch(top.tolist(), low.tolist(), physicsClientId=client)
        z = np.array([h[3][2] for h in hits])
        assert all(h[0] in bodies for h in hits)
        np.testing.assert_allclose(z, hf.height_at(xy[:, 0], xy[:, 1]), atol=2e-3)
    finally:
        p.disconnect(client)
