"""Hand cases with known answers: the fast method decides every one; the paper method agrees
wherever it decides. Truth is stated per case (geometry worked out by hand)."""

from __future__ import annotations

import numpy as np
import pytest

from planner.visibility import Status, label_pair, verify_label
from tests.planner.visibility.worlds import (
    B,
    icosphere_mesh,
    l_prism_mesh,
    room_mesh,
    shells_mesh,
    world,
)

A = B([2, 10, 2], [6, 14, 6])
Z = B([34, 10, 2], [38, 14, 6])


ROOM = ([10, 5, 0], [30, 35, 16])  # a hollow mesh: walls 2 m, cavity [12, 28] x [7, 33] x [2, 14]
IN_ROOM_A, IN_ROOM_B = B([13, 17, 4], [16, 23, 10]), B([24, 17, 4], [27, 23, 10])


def ridge_world():
    x = np.linspace(0, 40, 41)
    h = np.tile(np.where(np.abs(x - 20) < 3, 12.0 - np.abs(x - 20) * 2, 1.0), (41, 1))
    return world([("heights", [0, 0], [40, 40], h)])


CASES = {
    # a 8 m wall across the whole world between the boxes
    "thick wall": (lambda: world([B([16, 0, 0], [24, 40, 20])]), A, Z, Status.OCCLUDED),
    "0.2 m wall": (lambda: world([B([19.9, 0, 0], [20.1, 40, 20])]), A, Z, Status.OCCLUDED),
    # a 0.4 m slit at y in [11.8, 12.2], straight between the boxes' centres
    "slit": (
        lambda: world([B([19.9, 0, 0], [20.1, 11.8, 20]), B([19.9, 12.2, 0], [20.1, 40, 20])]),
        A,
        Z,
        Status.PARTIAL,
    ),
    # the same slit, boxes at y in [2, 4]: a line through the slit needs |dy| > 15 over 32 m
    "slit off-axis": (
        lambda: world([B([19.9, 0, 0], [20.1, 11.8, 20]), B([19.9, 12.2, 0], [20.1, 40, 20])]),
        B([2, 2, 2], [6, 4, 6]),
        B([34, 2, 2], [38, 4, 6]),
        Status.OCCLUDED,
    ),
    # terrain ridge at x = 20 over 6 m is above 6 m high; the boxes stay below 5 m
    "terrain ridge": (
        ridge_world,
        B([2, 10, 2], [6, 14, 5]),
        B([34, 10, 2], [38, 14, 5]),
        Status.OCCLUDED,
    ),
    "over the ridge": (
        ridge_world,
        B([2, 10, 14], [6, 14, 18]),
        B([34, 10, 14], [38, 14, 18]),
        Status.FULL,
    ),
    # walls x in [14, 16] (y <= 23) and x in [24, 26] (y >= 17): a line passing both needs a
    # y-slope below -0.6, the boxes allow at most 10 / 28
    "staggered buildings": (
        lambda: world([B([14, 0, 0], [16, 23, 20]), B([24, 17, 0], [26, 40, 20])]),
        B([2, 15, 2], [6, 25, 6]),
        B([34, 15, 2], [38, 25, 6]),
        Status.OCCLUDED,
    ),
    # the whole hull inside a closed sphere mesh: every segment lies inside the solid
    "hull inside a mesh": (
        lambda: world([icosphere_mesh([20, 20, 10], 9, 2)]),
        B([15, 18, 8], [17, 20, 10]),
        B([23, 20, 10], [25, 22, 12]),
        Status.OCCLUDED,
    ),
    "behind a mesh": (
        lambda: world([icosphere_mesh([20, 20, 10], 9, 2)]),
        B([2, 18, 8], [5, 21, 11]),
        B([35, 18, 8], [38, 21, 11]),
        Status.OCCLUDED,
    ),
    # a closed L-shaped (non-convex) prism mesh, arms 12 m long and 3 m wide, 20 m high,
    # its corner at (16, 4): the arm along y covers x in [16, 19], y in [4, 16]
    "behind a non-convex mesh": (
        lambda: world([l_prism_mesh([16, 4, 0], 12, 20)]),
        A,
        Z,
        Status.OCCLUDED,
    ),
    # a wall entering the shaft [2, 38] x [10, 14] x [2, 6] by 5 cm: about 1e-4 of the segments
    # are blocked, too few for sampling; the blocked witness is aimed at the piece
    "grazing wall": (lambda: world([B([19, 13.95, 0], [21, 20, 20])]), A, Z, Status.PARTIAL),
    # a region under the terrain (flat ground 1 m high outside the ridge)
    "region under terrain": (
        ridge_world,
        B([2, 10, 2], [6, 14, 5]),
        B([10, 10, 0], [14, 14, 0.5]),
        Status.OCCLUDED,
    ),
    # the cavity of a room is free: a partition x in [19, 21], y <= 19 leaves y > 19 open
    "room: past a partition": (
        lambda: world([room_mesh(*ROOM, 2.0), B([19, 7, 2], [21, 19, 14])]),
        IN_ROOM_A,
        IN_ROOM_B,
        Status.PARTIAL,
    ),
    # a shell nested in the cavity (x in [18, 22], wall to wall) is solid: it hides B from A
    "room: block in the cavity": (
        lambda: world(
            [shells_mesh((*ROOM,), ([12, 7, 2], [28, 33, 14], "in"), ([18, 7, 2], [22, 33, 14]))]
        ),
        IN_ROOM_A,
        IN_ROOM_B,
        Status.OCCLUDED,
    ),
    # from the cavity out through the walls, and past the whole room from outside
    "room: out through the wall": (
        lambda: world([room_mesh(*ROOM, 2.0)]),
        IN_ROOM_A,
        B([34, 17, 4], [38, 23, 10]),
        Status.OCCLUDED,
    ),
    "room: seen from outside": (
        lambda: world([room_mesh(*ROOM, 2.0)]),
        B([2, 17, 4], [6, 23, 10]),
        B([34, 17, 4], [38, 23, 10]),
        Status.OCCLUDED,
    ),
    "2D wall": (
        lambda: world([B([19, 0], [21, 30])], dims=2),
        B([2, 2], [6, 6]),
        B([34, 2], [38, 6]),
        Status.OCCLUDED,
    ),
    "2D around the wall": (
        lambda: world([B([19, 0], [21, 30])], dims=2),
        B([2, 2], [6, 6]),
        B([22, 32], [26, 36]),
        Status.PARTIAL,
    ),
}


@pytest.fixture(scope="module")
def worlds():
    cache = {}

    def get(name):
        if name not in cache:
            cache[name] = CASES[name][0]()
        return cache[name]

    return get


@pytest.mark.parametrize("name", list(CASES))
def test_fast_method_decides_the_hand_case(name, worlds):
    _, a, b, truth = CASES[name]
    w = worlds(name)
    lab = label_pair(w, a, b)
    assert lab.status is truth, lab
    assert verify_label(w, a, b, label=lab)
    assert lab.tests >= 1
    # deterministic for a seed
    assert label_pair(w, a, b) == lab


@pytest.mark.parametrize("name", list(CASES))
def test_paper_method_agrees_on_the_hand_case(name, worlds):
    _, a, b, truth = CASES[name]
    w = worlds(name)
    lab = label_pair(w, a, b, method="paper")
    assert lab.status in (truth, Status.UNKNOWN), lab
    assert verify_label(w, a, b, label=lab)


def test_paper_method_decides_the_walls_and_the_ridge(worlds):
    for name in ("thick wall", "0.2 m wall", "slit off-axis", "terrain ridge", "2D wall", "slit"):
        _, a, b, truth = CASES[name]
        assert label_pair(worlds(name), a, b, method="paper").status is truth, name


def test_joint_occluders_need_the_split(worlds):
    _, a, b, _ = CASES["staggered buildings"]
    w = worlds("staggered buildings")
    lab = label_pair(w, a, b)
    assert lab.proof == "split" and lab.tests > 6
    assert label_pair(w, a, b, budget=0).status is Status.UNKNOWN


def test_verify_label_rejects_false_claims(worlds):
    from planner.visibility import Label

    _, a, b, _ = CASES["thick wall"]
    w = worlds("thick wall")
    assert not verify_label(w, a, b, label=Label(status=Status.FULL, proof="hull"))
    seg = (tuple(a.center), tuple(b.center))
    bogus = Label(status=Status.PARTIAL, proof="witness", free_segment=seg, blocked_segment=seg)
    assert not verify_label(w, a, b, label=bogus)
    _, a2, b2, _ = CASES["slit"]
    assert not verify_label(
        worlds("slit"), a2, b2, label=Label(status=Status.OCCLUDED, proof="parity")
    )
    assert verify_label(w, a, b, label=Label(status=Status.UNKNOWN, proof="none"))
