"""The independent re-proofs behind ``check`` (planner.visibility.recheck): they decide true
labels with every prover test disabled, refuse false claims, and bound their work."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from planner.visibility import Label, Status, fast, mesh_pieces, occluders, paper, verify_label
from planner.visibility.recheck import full_again, occluded_again, solids
from planner.world import world as world_module
from tests.planner.visibility.worlds import B, l_prism_mesh, room_mesh, shells_mesh, world

CONTEXT = importlib.import_module("planner.visibility.context")  # the module, not context()

OCC = Label(status=Status.OCCLUDED, proof="claimed")
FULL = Label(status=Status.FULL, proof="claimed")
ANGLE = 0.5  # rad: an L-prism arm at an angle to every axis


def _rotated(local_xy, z, half=0.5):
    """A small box around the point of the rotated L's local frame (origin (16, 4))."""
    c, s = np.cos(ANGLE), np.sin(ANGLE)
    x, y = local_xy
    p = np.array([16 + c * x - s * y, 4 + s * x + c * y, z])
    return B(p - half, p + half)


def ridge():
    x = np.linspace(0, 40, 41)
    h = np.tile(np.where(np.abs(x - 20) < 3, 12.0 - np.abs(x - 20) * 2, 1.0), (41, 1))
    return world([("heights", [0, 0], [40, 40], h)])


ROOM = room_mesh([10, 5, 0], [30, 35, 16], 2.0)
A_IN, B_IN = B([13, 17, 4], [16, 23, 10]), B([24, 17, 4], [27, 23, 10])
TRUE = {
    # name: (world, a, b, label), each true by hand geometry
    "thick wall": (lambda: world([B([16, 0, 0], [24, 40, 20])]), B([2, 10, 2], [6, 14, 6]),
                   B([34, 10, 2], [38, 14, 6]), OCC),
    "staggered walls (needs a split)": (
        lambda: world([B([14, 0, 0], [16, 23, 20]), B([24, 17, 0], [26, 40, 20])]),
        B([2, 15, 2], [6, 25, 6]), B([34, 15, 2], [38, 25, 6]), OCC),
    "terrain ridge": (ridge, B([2, 10, 2], [6, 14, 5]), B([34, 10, 2], [38, 14, 5]), OCC),
    "under the terrain": (ridge, B([2, 10, 2], [6, 14, 5]), B([10, 10, 0], [14, 14, 0.5]), OCC),
    "over the ridge": (ridge, B([2, 10, 14], [6, 14, 18]), B([34, 10, 14], [38, 14, 18]), FULL),
    # the L's arm along local y covers local x in [0, 3], y in [0, 12]: lines at local y ~ 7
    "behind a rotated non-convex mesh": (
        lambda: world([l_prism_mesh([16, 4, 0], 12, 20, angle=ANGLE)]),
        _rotated((-8, 7), 4), _rotated((11, 7), 4), OCC),
    "room seen from outside": (lambda: world([ROOM]), B([2, 17, 4], [6, 23, 10]),
                               B([34, 17, 4], [38, 23, 10]), OCC),
    "block in a room's cavity": (
        lambda: world([shells_mesh(([10, 5, 0], [30, 35, 16]), ([12, 7, 2], [28, 33, 14], "in"),
                                   ([18, 7, 2], [22, 33, 14]))]), A_IN, B_IN, OCC),
    "in a room's cavity": (lambda: world([ROOM]), A_IN, B_IN, FULL),
}  # fmt: skip


def _no_provers(monkeypatch):
    def boom(*_a, **_k):
        raise AssertionError("a prover test was used by the re-proof")

    for mod, name in (
        (occluders, "convex_occluder"),
        (occluders, "curtain"),
        (occluders, "parity"),
        (CONTEXT, "convex_components"),
        (mesh_pieces, "convex_components"),
        (mesh_pieces, "shell_crossing"),
        (paper, "Decomposition"),
        (fast, "label_fast"),
        (world_module.World, "hull_free"),
        (world_module.World, "box_occupancy"),
        (world_module.fcl, "collide"),
    ):
        monkeypatch.setattr(mod, name, boom)


@pytest.mark.parametrize("name", list(TRUE))
def test_recheck_proves_true_labels_without_any_prover_test(name, monkeypatch):
    make, a, b, label = TRUE[name]
    w = make()
    _no_provers(monkeypatch)
    assert verify_label(w, a, b, label=label)
    assert verify_label(w, b, a, label=label)  # symmetric


def test_recheck_refuses_false_claims():
    slit = world([B([19.9, 0, 0], [20.1, 11.8, 20]), B([19.9, 12.2, 0], [20.1, 40, 20])])
    a, b = B([2, 10, 2], [6, 14, 6]), B([34, 10, 2], [38, 14, 6])
    assert not occluded_again(slit, a, b) and not full_again(slit, a, b)
    room = world([ROOM, B([19, 7, 2], [21, 19.99, 14]), B([19, 20.01, 2], [21, 33, 14])])
    assert not room.segment_blocked([14.5, 20, 7], [25.5, 20, 7])  # through the 2 cm slit
    assert not occluded_again(room, A_IN, B_IN)
    # touching counts as blocked: a hull that touches a box corner is not FULL
    corner = world([B([10, 10, 0], [12, 12, 4])])
    assert not full_again(corner, B([2, 2, 2], [4, 4, 4]), B([10, 10, 4], [11, 11, 5]))
    # a hull wholly inside a solid meets no triangle, and is still not FULL
    inside = world([B([0, 0, 0], [40, 40, 10])])
    assert not full_again(inside, B([2, 2, 2], [4, 4, 4]), B([30, 30, 2], [34, 34, 4]))


def test_recheck_work_is_bounded():
    make, a, b, _ = TRUE["staggered walls (needs a split)"]
    w = make()
    assert not occluded_again(w, a, b, budget=1)
    assert occluded_again(w, a, b, budget=64)


def test_room_shells_are_certified_by_their_own_test():
    """The room's outer shell does not lie in the solid (its cavity is free); the shell still
    separates its polytope from a box outside; a solid block's polytope lies in the solid."""
    w = world(
        [
            shells_mesh(([10, 5, 0], [30, 35, 16]), ([12, 7, 2], [28, 33, 14], "in")),
            shells_mesh(([0, 0, 0], [4, 4, 4])),
        ]
    )
    data = solids(w)
    bounds = [(tuple(lo), tuple(hi)) for _, lo, hi, _, _ in data.shells]
    outer = bounds.index(((10.0, 5.0, 0.0), (30.0, 35.0, 16.0)))
    block = bounds.index(((0.0, 0.0, 0.0), (4.0, 4.0, 4.0)))
    assert not data.shell_in_solid(outer) and data.shell_in_solid(block)
    outside, cavity = (np.array([34.0, 17, 4]), np.array([38.0, 23, 10])), (
        np.array([13.0, 17, 4]),
        np.array([16.0, 23, 10]),
    )
    assert data.crossed(outer, [outside]) and not data.crossed(outer, [cavity])
