"""Tiled terrain collision (planner.world.terrain_fcl) answers as one BVH of all the triangles."""

from __future__ import annotations

import fcl
import numpy as np

import planner.world.terrain_fcl as tf
from planner.core.geometry import Box
from planner.scene import load_scene
from planner.world import World
from tests.paths import DATA


def test_tiles_touch_exactly_when_the_whole_surface_does(monkeypatch):
    monkeypatch.setattr(tf, "TILE", 3)  # 8 x 8 squares -> 9 tiles, ragged at the edges
    world = World(load_scene(DATA / "scenes" / "png_terrain.toml"))
    (solid,) = world.solids
    tiled = world._fcl[0]
    assert isinstance(tiled, tf.TerrainFCL) and len(tiled.tiles) == 9
    whole = tf.bvh_object(solid.vertices, solid.faces)
    req = fcl.CollisionRequest(num_max_contacts=1, enable_contact=False)
    rng = np.random.default_rng(11)
    hits = 0
    for _ in range(400):
        c = rng.uniform([-2, -2, -1], [18, 18, 6])
        h = rng.uniform(0.05, 3.0, size=3)
        lo, hi = c - h, c + h
        obj = fcl.CollisionObject(fcl.Box(*(2 * h)), fcl.Transform(c))
        res = fcl.CollisionResult()
        fcl.collide(obj, whole, req, res)
        assert tiled.touches(obj, req, lo=lo, hi=hi) == res.is_collision, (lo, hi)
        hits += res.is_collision
    assert 40 < hits < 360  # both answers occur
    # and through the World: occupancy of a box straddling a tile seam
    assert world.box_occupancy(Box((5.0, 7.0, 0.0), (7.0, 9.0, 6.0))).name == "MIXED"
