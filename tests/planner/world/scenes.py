"""Helpers for the world / shapes tests: scenes built in code, random worlds, samplers."""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from planner.core.geometry import Box
from planner.scene import (
    BoxObstacle,
    HeightmapObstacle,
    MeshObstacle,
    PlannerOptions,
    Scene,
    Spec,
    TurbineObstacle,
)


def make_scene(obstacles, *, dims: int = 3, lo=None, hi=None) -> Scene:
    """A scene with the given obstacle dataclasses (indices are rewritten in order)."""
    lo = lo if lo is not None else (0.0,) * dims
    hi = hi if hi is not None else (64.0,) * dims
    obs = [dataclasses.replace(o, index=k) for k, o in enumerate(obstacles)]
    return Scene(
        path="",
        name="test",
        description="",
        dimensions=dims,
        bounds=Box.of(lo, hi),
        spec=Spec(formula="true", horizon=1),
        planner=PlannerOptions(),
        robots=(),
        regions=(),
        obstacles=tuple(obs),
    )


def box(lo, hi) -> BoxObstacle:
    return BoxObstacle(index=0, box=Box.of(lo, hi))


def terrain(heights, lo=(0.0, 0.0), hi=(64.0, 64.0)) -> HeightmapObstacle:
    return HeightmapObstacle(
        index=0, footprint=Box.of(lo, hi), heights=np.asarray(heights, dtype=np.float64)
    )


def mesh(tm: trimesh.Trimesh) -> MeshObstacle:
    return MeshObstacle(
        index=0,
        file="<code>",
        vertices=np.asarray(tm.vertices, np.float64),
        faces=np.asarray(tm.faces, np.int64),
    )


def sphere(centre, radius, subdivisions: int = 2) -> MeshObstacle:
    tm = trimesh.creation.icosphere(subdivisions=subdivisions, radius=radius)
    tm.apply_translation(centre)
    return mesh(tm)


def turbine(x, y, z=0.0, **kw) -> TurbineObstacle:
    return TurbineObstacle(index=0, position=(float(x), float(y), float(z)), **kw)


def wind_farm(n: int = 16, *, seed: int = 0, size: float = 400.0, grid: int = 65) -> Scene:
    """``n`` turbines on a seeded rolling heightmap (a stand-in for the survey scene)."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(0, 1, grid)
    gx, gy = np.meshgrid(xs, xs)
    h = 4 + 3 * np.sin(6 * gx + 1) * np.cos(5 * gy) + rng.uniform(0, 0.5, gx.shape)
    t = terrain(h, (0.0, 0.0), (size, size))
    obs = [t]
    k = int(np.ceil(np.sqrt(n)))
    spacing = size / (k + 1)
    from planner.world.terrain import heightfield_of

    hf = heightfield_of(t, 0.0)
    for m in range(n):
        x = spacing * (1 + m % k) + rng.uniform(-5, 5)
        y = spacing * (1 + m // k) + rng.uniform(-5, 5)
        z = float(hf.height_at(np.array([x]), np.array([y]))[0]) - 1.0
        obs.append(
            turbine(
                x,
                y,
                z,
                hub_height=40.0,
                rotor_radius=20.0,
                tower_radius=2.0,
                yaw_deg=float(rng.uniform(0, 360)),
                rotor_deg=float(rng.uniform(0, 120)),
                blade_width=1.5,
                blade_thickness=0.6,
            )
        )
    return make_scene(obs, lo=(0.0, 0.0, 0.0), hi=(size, size, 80.0))


def sample_in(b: Box, n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, d) points: the corners of b first, then uniform samples."""
    c = b.corners()
    u = rng.uniform(b.lo_arr, b.hi_arr, size=(max(n - len(c), 0), b.dims))
    return np.concatenate([c, u])[:n]


def box_mesh(lo, hi) -> MeshObstacle:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    tm = trimesh.creation.box(extents=hi - lo)
    tm.apply_translation((lo + hi) / 2)
    return mesh(tm)


def random_world(seed: int) -> Scene:
    """A seeded 64^3 world: rolling terrain, boxes, thin walls, meshes (spheres, box meshes)
    and a turbine."""
    rng = np.random.default_rng(seed)
    g = 9
    h = rng.uniform(0.0, 6.0, (g, g))
    obs = [terrain(h)]
    for _ in range(6):
        lo = rng.uniform((0, 0, 0), (56, 56, 20))
        obs.append(box(lo, lo + rng.uniform((2, 2, 4), (10, 10, 30))))
    for _ in range(3):  # thin walls (0.1 .. 0.3 m)
        lo = rng.uniform((4, 4, 0), (52, 52, 10))
        size = rng.uniform((8, 0.1, 6), (20, 0.3, 25))
        if rng.uniform() < 0.5:
            size = size[[1, 0, 2]]
        obs.append(box(lo, lo + size))
    for _ in range(2):
        obs.append(
            sphere(
                rng.uniform((10, 10, 15), (54, 54, 45)), float(rng.uniform(2, 7)), subdivisions=2
            )
        )
    lo = rng.uniform((5, 5, 20), (50, 50, 40))
    obs.append(box_mesh(lo, lo + rng.uniform((2, 2, 2), (10, 10, 10))))
    obs.append(
        turbine(
            *rng.uniform((15, 15), (50, 50)),
            0.0,
            hub_height=30.0,
            rotor_radius=12.0,
            yaw_deg=float(rng.uniform(0, 360)),
            rotor_deg=float(rng.uniform(0, 120)),
            tower_radius=1.0,
        )
    )
    return make_scene(obs)
