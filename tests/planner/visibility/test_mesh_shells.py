"""Meshes with several shells (cavities, shells nested in cavities, disjoint, touching and
overlapping parts): which shells become convex pieces, against hand-computed geometry and the
World's own membership (winding numbers); the hollow-room defect for both methods."""

from __future__ import annotations

import importlib

import numpy as np
import pytest

from planner.visibility import Status, context, label_pair, verify_label
from planner.visibility.mesh_pieces import closed_chain, convex_components
from tests.planner.visibility.worlds import (
    B,
    legacy_convex_components,
    room_mesh,
    shells_mesh,
    world,
)

CONTEXT = importlib.import_module("planner.visibility.context")  # the module, not context()

LO, HI = (0, 0, 0), (10, 10, 10)  # an outer box
CI = (2, 2, 2), (8, 8, 8)  # and a cavity 2 m inside it
CONFIGS = {
    # name: (shells, bounds (lo, hi) of the shells kept as pieces)
    "one box": ([(LO, HI)], [(LO, HI)]),
    "two disjoint boxes": ([(LO, HI), ((20, 0, 0), (24, 4, 4))], [(LO, HI), ((20, 0, 0), (24, 4, 4))]),
    "hollow room": ([(LO, HI), (*CI, "in")], []),
    "box nested in a box": ([(LO, HI), CI], [(LO, HI), CI]),
    "block in a room's cavity": ([(LO, HI), (*CI, "in"), ((4, 4, 4), (6, 6, 6))], [((4, 4, 4), (6, 6, 6))]),
    # an inward box around an outward one, no outer shell: the inner box has w = 0 (free)
    "box in an inverted box": ([((0, 0, 0), (10, 10, 10), "in"), ((4, 4, 4), (6, 6, 6)),
                                ((20, 0, 0), (40, 20, 20))], [((20, 0, 0), (40, 20, 20))]),
    "overlapping boxes": ([((0, 0, 0), (2, 2, 2)), ((1, 1, 1), (3, 3, 3))],
                          [((0, 0, 0), (2, 2, 2)), ((1, 1, 1), (3, 3, 3))]),
    "touching boxes": ([((0, 0, 0), (1, 1, 1)), ((1, 0.2, 0.2), (2, 0.8, 0.8))],
                       [((0, 0, 0), (1, 1, 1)), ((1, 0.2, 0.2), (2, 0.8, 0.8))]),
    "room with a box against its outer wall": ([(LO, HI), (*CI, "in"), ((10, 2, 2), (12, 4, 4))],
                                                [((10, 2, 2), (12, 4, 4))]),
    "block touching the cavity walls": ([(LO, HI), (*CI, "in"), ((2, 2, 2.5), (3, 3, 3))],
                                        [((2, 2, 2.5), (3, 3, 3))]),
}  # fmt: skip


def _bounds(pieces):
    return sorted((tuple(p.vertices.min(0)), tuple(p.vertices.max(0))) for p in pieces)


@pytest.mark.parametrize("name", list(CONFIGS))
def test_pieces_of_shell_configurations(name):
    parts, want = CONFIGS[name]
    w = world([shells_mesh(*parts)], bounds=B([-5, -5, -5], [45, 45, 25]))
    got = _bounds(convex_components(w.solids[0]))
    want = sorted((tuple(map(float, lo)), tuple(map(float, hi))) for lo, hi in want)
    assert len(got) == len(want) and np.allclose(np.array(got), np.array(want)), got
    # every kept piece lies in the solid by the World's winding-number membership
    for p in convex_components(w.solids[0]):
        assert w.contains(_points_in(p, np.random.default_rng(0), 200)).all(), name


def _points_in(piece, rng, n: int) -> np.ndarray:
    """Up to n points of the piece (rejection sampling in its vertex bounds)."""
    lo, hi = piece.vertices.min(0), piece.vertices.max(0)
    x = lo + rng.random((20 * n, 3)) * (hi - lo)
    x = x[np.all(x @ piece.planes[:, :3].T <= piece.planes[:, 3], axis=1)]
    return x[:n]


def _random_shells(rng: np.random.Generator) -> list:
    """Boxes nested in boxes (orientation alternating, or random), disjoint and touching."""
    parts = []
    for _ in range(rng.integers(1, 4)):
        lo = rng.uniform(0, 20, 3)
        size = rng.uniform(6, 14, 3)
        inward = bool(rng.random() < 0.2)
        for _ in range(rng.integers(1, 4)):  # a nest: each shell well inside the previous
            parts.append((lo, lo + size, "in") if inward else (lo, lo + size))
            inward = not inward if rng.random() < 0.8 else inward
            m = rng.uniform(0.1, 0.3) * size
            lo, size = lo + m, size - 2 * m * rng.uniform(1.0, 1.5)
            if rng.random() < 0.2:  # touch the enclosing shell's wall
                lo = lo - m
    return parts


def test_pieces_lie_in_the_solid_on_random_shell_meshes():
    """Truth: the World's membership (winding numbers) at points sampled in every piece."""
    rng = np.random.default_rng(5)
    kept = dropped = 0
    for _ in range(40):
        parts = _random_shells(rng)
        w = world([shells_mesh(*parts)], bounds=B([-5, -5, -5], [45, 45, 45]))
        pieces = convex_components(w.solids[0])
        kept += len(pieces)
        dropped += len(parts) - len(pieces)
        for p in pieces:
            x = _points_in(p, rng, 100)
            assert len(x) and w.contains(x).all(), parts
    assert kept > 20 and dropped > 20, (kept, dropped)


def test_a_non_closed_mesh_gives_no_pieces():
    _, v, f = shells_mesh((LO, HI))
    assert closed_chain(f) and not closed_chain(f[1:])
    w = world([("mesh", v, f)])
    solid = w.solids[0]
    open_solid = type(solid)(**{**{k: getattr(solid, k) for k in solid.__slots__},
                                "faces": solid.faces[1:]})  # fmt: skip
    assert convex_components(solid) and not convex_components(open_solid)


# ---------------------------------------------------------------- the hollow-room defect


def slit_room():
    """A room (walls 2 m) whose cavity holds a partition x in [19, 21] with a 2 cm slit at
    y = 20: between A and B only segments through the slit are free (too few to sample)."""
    return world(
        [
            room_mesh([10, 5, 0], [30, 35, 16], 2.0),
            B([19, 7, 2], [21, 19.99, 14]),
            B([19, 20.01, 2], [21, 33, 14]),
        ]
    )


SLIT_A, SLIT_B = B([13, 17, 4], [16, 23, 10]), B([24, 17, 4], [27, 23, 10])
THROUGH_SLIT = ([14.5, 20, 7], [25.5, 20, 7])  # hand-computed free segment


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_a_room_cavity_is_not_solid(method, monkeypatch):
    w = slit_room()
    assert not w.segment_blocked(*THROUGH_SLIT)
    assert not any(p.solid == 0 for p in context(w).pieces)  # the room is not one piece
    lab = label_pair(w, SLIT_A, SLIT_B, method=method)
    assert lab.status in (Status.PARTIAL, Status.UNKNOWN), lab
    assert verify_label(w, SLIT_A, SLIT_B, label=lab)
    # the flawed rule (outer shell = piece) proves the false OCCLUDED; check refuses it
    monkeypatch.setattr(CONTEXT, "convex_components", legacy_convex_components)
    w = slit_room()
    bad = label_pair(w, SLIT_A, SLIT_B, method=method)
    assert bad.status is Status.OCCLUDED, bad
    assert not verify_label(w, SLIT_A, SLIT_B, label=bad)
