"""The per-world precomputation of the visibility tests, kept with the World it belongs to.

:class:`Context` indexes a world's convex pieces (plus the exact convex components of its
meshes), heightfields and triangle edges once; :func:`context` builds it on first use and
stores it in the world's ``derived`` cache, so it lives exactly as long as that World (no
module-level state: a worker process that rebuilds the World rebuilds its Context).
"""

from __future__ import annotations

import numpy as np

from planner.core.boxindex import BoxIndex
from planner.core.pieces import PieceChain, stack_pieces
from planner.visibility.geom import pad_planes
from planner.visibility.mesh_pieces import convex_components, surface_shells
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
        pieces = PieceChain(
            [
                world.pieces,
                tuple(
                    p
                    for sol in world.solids
                    if not sol.exact_pieces and not sol.surface  # open meshes bound no solid
                    for p in convex_components(sol)
                ),
            ]
        )
        self.pieces = pieces
        self.piece_planes, self.piece_lo, self.piece_hi, _ = stack_pieces(pieces)
        self.piece_index = BoxIndex(self.piece_lo, self.piece_hi)  # candidate_pieces' grid
        surf = [s for sol in world.solids if not sol.exact_pieces for s in surface_shells(sol)]
        self.shells = (  # closed positive convex mesh shells, for the shell-crossing proof
            pad_planes([s[0] for s in surf]),
            np.array([s[1] for s in surf]).reshape(-1, 3),
            np.array([s[2] for s in surf]).reshape(-1, 3),
        )
        self.heightfields = list(world.heightfields)
        # no terrain column reaches above this height (their tops are surface minima)
        self.terrain_top = max((float(np.max(h.heights)) for h in self.heightfields), default=-np.inf)
        verts = np.asarray(world.vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(world.faces, dtype=np.int64).reshape(-1, 3)
        self.tris = verts[faces]
        self.tri_lo = self.tris.min(axis=1) if len(faces) else np.zeros((0, 3))
        self.tri_hi = self.tris.max(axis=1) if len(faces) else np.zeros((0, 3))
        e = np.sort(
            np.stack([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]], axis=1), axis=2
        )
        # one int64 key per edge (a * n + b sorts like (a, b)): 1D unique is far faster than
        # unique over rows on the millions of edges of a large terrain
        n = max(len(verts), 1)
        keys, inv = np.unique(e.reshape(-1, 2) @ np.array([n, 1]), return_inverse=True)
        uniq = np.stack([keys // n, keys % n], axis=1)
        self.edges = uniq  # (E, 2) vertex ids
        self.face_edges = inv.reshape(-1, 3)  # (m, 3) edge ids
        self.verts = verts
        bl = world.scene.bounds.lifted()
        self.scale = float(np.max(np.abs(np.concatenate([bl.lo_arr, bl.hi_arr]))) + 1.0)
