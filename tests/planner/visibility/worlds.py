"""Scenes built in code for the visibility tests (no scene files needed)."""

from __future__ import annotations

import numpy as np

from planner.core.geometry import Box, ConvexPiece
from planner.scene import (
    BoxObstacle,
    HeightmapObstacle,
    MeshObstacle,
    PlannerOptions,
    Scene,
    Spec,
)
from planner.visibility.mesh_pieces import _Mesh
from planner.world import World


def B(lo, hi) -> Box:
    return Box.of(lo, hi)


def scene(obstacles, *, dims: int = 3, bounds=None) -> Scene:
    if bounds is None:
        bounds = B([0, 0, 0], [40, 40, 20]) if dims == 3 else B([0, 0], [40, 40])
    obs = []
    for k, o in enumerate(obstacles):
        if isinstance(o, Box):
            obs.append(BoxObstacle(index=k, box=o))
        elif isinstance(o, tuple) and o[0] == "heights":
            _, lo, hi, h = o
            obs.append(
                HeightmapObstacle(index=k, footprint=B(lo, hi), heights=np.asarray(h, float))
            )
        elif isinstance(o, tuple) and o[0] in ("mesh", "open"):
            _, v, f = o
            obs.append(
                MeshObstacle(
                    index=k,
                    file="",
                    vertices=np.asarray(v, float),
                    faces=np.asarray(f, np.int64),
                    closed=o[0] == "mesh",
                )
            )
        else:
            raise TypeError(o)
    return Scene(
        path="",
        name="t",
        description="",
        dimensions=dims,
        bounds=bounds,
        spec=Spec(formula="true", horizon=1),
        planner=PlannerOptions(),
        robots=(),
        regions=(),
        obstacles=tuple(obs),
    )


def world(obstacles, **kw) -> World:
    return World(scene(obstacles, **kw))


def icosphere_mesh(centre, radius, subdiv: int = 1):
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=subdiv, radius=radius)
    return ("mesh", m.vertices + np.asarray(centre, float), m.faces)


def box_mesh(lo, hi):
    import trimesh

    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    m = trimesh.creation.box(extents=hi - lo)
    return ("mesh", m.vertices + (lo + hi) / 2, m.faces)


def l_prism_mesh(origin, size: float, height: float, *, angle: float = 0.0):
    """A closed non-convex L-shaped prism (arm width size/4), rotated about z by ``angle``."""
    import trimesh

    s = size
    v = np.array([(0, 0), (s, 0), (s, s / 4), (s / 4, s / 4), (s / 4, s), (0, s)], float)
    f = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]])
    m = trimesh.creation.extrude_triangulation(v, f, height)
    c, sn = np.cos(angle), np.sin(angle)
    rot = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
    return ("mesh", m.vertices @ rot.T + np.asarray(origin, float), m.faces)


def shells_mesh(*parts):
    """One mesh obstacle made of several shells: each part is (lo, hi) for an outward box, or
    (lo, hi, "in") for an inward one (a cavity)."""
    import trimesh

    ms = []
    for part in parts:
        lo, hi = np.asarray(part[0], float), np.asarray(part[1], float)
        m = trimesh.creation.box(extents=hi - lo)
        m.apply_translation((lo + hi) / 2)
        if len(part) > 2 and part[2] == "in":
            m.invert()
        ms.append(m)
    m = trimesh.util.concatenate(ms)
    return ("mesh", m.vertices, m.faces)


def room_mesh(lo, hi, wall: float):
    """A hollow closed box (an outward outer box, an inward inner box ``wall`` m inside)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return shells_mesh((lo, hi), (lo + wall, hi - wall, "in"))


def legacy_convex_components(sol):
    """The flawed rule this repository once had: every closed, outward, convex shell of a mesh
    is a piece, whatever the other shells are (a cavity inside it is ignored)."""
    m = _Mesh(np.asarray(sol.vertices, float), np.asarray(sol.faces, np.int64))
    out = []
    for k in np.flatnonzero(m.convex):
        v = m.verts[np.unique(m.faces[m.parts[k]])]
        out.append(ConvexPiece(vertices=v, planes=m.planes[k], solid=sol.index))
    return out
