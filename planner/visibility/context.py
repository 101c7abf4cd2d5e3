"""The per-world precomputation of the visibility tests, kept with the World it belongs to.

:class:`Context` indexes a world's convex pieces (plus the exact convex components of its
meshes), heightfields and triangle edges once; :func:`context` builds it on first use and
stores it in the world's ``derived`` cache, so it lives exactly as long as that World (no
module-level state: a worker process that rebuilds the World rebuilds its Context).
"""

from __future__ import annotations

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from planner.core.geometry import ConvexPiece, Solid
from planner.visibility.geom import pad_planes
from planner.world import World

CONTEXT_KEY = "planner.visibility.context"


def context(world: World) -> Context:
    """The world's :class:`Context`, built once and kept in ``world.derived``."""
    ctx = world.derived.get(CONTEXT_KEY)
    if not isinstance(ctx, Context):
        ctx = Context(world)
        world.derived[CONTEXT_KEY] = ctx
    return ctx


class Context:
    """Per-world precomputation shared by every label of that world (never mutated after init).

    Args:
        world: the ``planner.world.World`` whose pieces, heightfields and triangles it indexes.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        pieces = tuple(world.pieces) + tuple(
            p for sol in world.solids if not sol.exact_pieces for p in convex_components(sol)
        )
        self.pieces = pieces
        self.piece_planes = pad_planes([np.asarray(p.planes, dtype=np.float64) for p in pieces])
        self.piece_lo = np.array([p.vertices.min(0) for p in pieces]).reshape(-1, 3)
        self.piece_hi = np.array([p.vertices.max(0) for p in pieces]).reshape(-1, 3)
        self.heightfields = list(world.heightfields)
        verts = np.asarray(world.vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(world.faces, dtype=np.int64).reshape(-1, 3)
        self.tris = verts[faces]
        self.tri_lo = self.tris.min(axis=1) if len(faces) else np.zeros((0, 3))
        self.tri_hi = self.tris.max(axis=1) if len(faces) else np.zeros((0, 3))
        e = np.sort(
            np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1), axis=2
        )
        uniq, inv = np.unique(e.reshape(-1, 2), axis=0, return_inverse=True)
        self.edges = uniq  # (E, 2) vertex ids
        self.face_edges = inv.reshape(-1, 3)  # (m, 3) edge ids
        self.verts = verts
        bl = world.scene.bounds.lifted()
        self.scale = float(np.max(np.abs(np.concatenate([bl.lo_arr, bl.hi_arr]))) + 1.0)


def convex_components(sol: Solid) -> list[ConvexPiece]:
    """Exact convex pieces of a mesh solid: each closed, outward, convex component.

    A closed outward-oriented component whose vertices all lie on the inner side of every face
    plane bounds exactly the intersection of those halfspaces (its convex hull).
    """
    faces = np.asarray(sol.faces, dtype=np.int64)
    verts = np.asarray(sol.vertices, dtype=np.float64)
    if len(faces) == 0:
        return []
    e = np.sort(np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1), axis=2)
    uniq, inv = np.unique(e.reshape(-1, 2), axis=0, return_inverse=True)
    nf = len(faces)
    g = coo_matrix(
        (np.ones(3 * nf), (np.repeat(np.arange(nf), 3), nf + inv.ravel())),
        shape=(nf + len(uniq), nf + len(uniq)),
    )
    _, comp = connected_components(g, directed=False)
    out = []
    for c in np.unique(comp[:nf]):
        f = faces[comp[:nf] == c]
        ids = np.unique(f)
        # closed: every edge used by exactly two faces of the component
        ce = np.sort(np.stack([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]], axis=1), axis=2).reshape(
            -1, 2
        )
        _, cnt = np.unique(ce, axis=0, return_counts=True)
        if np.any(cnt != 2):
            continue
        a, b, cc = verts[f[:, 0]], verts[f[:, 1]], verts[f[:, 2]]
        n = np.cross(b - a, cc - a)
        nn = np.linalg.norm(n, axis=1)
        if np.any(nn <= 1e-12):
            continue
        n /= nn[:, None]
        d = np.einsum("ij,ij->i", n, a)
        v = verts[ids]
        scale = 1e-9 * (1.0 + np.abs(v).max())
        if np.any(v @ n.T - d > scale):
            continue
        # outward: the centroid is strictly inside every face plane
        if np.any(v.mean(axis=0) @ n.T - d >= -scale):
            continue
        planes = np.c_[n, d]
        planes = planes[np.unique(np.round(planes, 9), axis=0, return_index=True)[1]]
        out.append(ConvexPiece(vertices=v, planes=planes, solid=sol.index))
    return out
