"""Adversarial closed meshes against both provers and ``check``, judged by exact ground truth.

Truth (``tests.planner.visibility.truth``) never uses the World: a segment is blocked iff it
meets a triangle or starts where the winding number is non-zero, decided in float where the sign
is certain and in rationals otherwise. Attacks: solid in a cavity in a solid (and one level
deeper), a cavity whose face lies on the outer wall, two solids in one mesh, an L-shaped outer
shell with a convex cavity, inverted shells, shells sharing a face, a box plus its own inverse
(a zero-volume surface), 1 mm walls, a box poking from the wall into the cavity, and all of it
rotated, scaled and shifted to non-round coordinates. (2D worlds have no meshes: the loader
refuses them.) Then: a deliberately wrong prover whose false labels ``check`` must reject, and a
true label ``check`` cannot re-prove (a thin curved wall), which the planner must survive.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import zlib

import numpy as np
import pytest
import trimesh

from planner.core.geometry import ConvexPiece
from planner.plan import PlanResult
from planner.scene import PlannerOptions, Region, Robot, Spec
from planner.solve import solve_scene
from planner.validate import validate_plan
from planner.visibility import Label, Status, label_pair, recheck, verify_label
from planner.visibility.geom import corners3
from planner.visibility.mesh_pieces import convex_components, shells
from planner.world import World
from tests.planner.visibility.truth import Truth
from tests.planner.visibility.worlds import (
    B,
    l_prism_mesh,
    legacy_convex_components,
    scene,
    shells_mesh,
    world,
)

CONTEXT = importlib.import_module("planner.visibility.context")  # the module, not context()
BOUNDS = B([-10, -10, -10], [50, 50, 30])
ANGLE, SCALE, SHIFT = 0.3141, 1.3719, np.array([3.21, 2.77, 1.113])


def _move(x):
    """The rotation about z, scale and shift that makes every coordinate non-round."""
    c, s = np.cos(ANGLE), np.sin(ANGLE)
    return (np.asarray(x, float) * SCALE) @ np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]).T + SHIFT


def _box(c, h=0.5, moved=False):
    c = _move(c) if moved else np.asarray(c, float)
    return B(c - h, c + h)


def _l_room():
    """A closed L-shaped prism (arms 5 m wide, 20 m long, 10 m high) with a convex inward
    cavity x in [1.5, 3.5], y in [5, 17], z in [2, 8] in its long arm."""
    _, v, f = l_prism_mesh([0, 0, 0], 20, 10)
    cav = trimesh.creation.box(extents=[2, 12, 6])
    cav.apply_translation([2.5, 11, 5])
    cav.invert()
    m = trimesh.util.concatenate([trimesh.Trimesh(v, f), cav])
    return ("mesh", m.vertices, m.faces)


NEST3 = (((0, 0, 0), (12, 12, 12)), ((2, 2, 2), (10, 10, 10), "in"), ((5, 5, 5), (7, 7, 7)))
_, _NV, _NF = shells_mesh(*NEST3)
IN_CAV = [(3, 3, 3), (9, 9, 9), (3, 6, 6), (9, 6, 6), (3, 9, 3)]  # cavity points of NEST3
GRAZE = ((3, 6.8, 6), (9, 7.2, 6))  # in NEST3's cavity, half behind the block: PARTIAL

# name: (mesh, pairs of box centres (half-size 0.5), centres moved by _move?)
ATTACKS = {
    "solid in a cavity in a solid": (
        shells_mesh(*NEST3), [(IN_CAV[0], IN_CAV[1]), (IN_CAV[2], IN_CAV[3]),
                              (IN_CAV[0], IN_CAV[4]), (IN_CAV[0], (15, 6, 6)), GRAZE], False),
    "hollow block in a cavity in a solid": (
        shells_mesh(((0, 0, 0), (14, 14, 14)), ((1, 1, 1), (13, 13, 13), "in"),
                    ((4, 4, 4), (10, 10, 10)), ((6, 6, 6), (8, 8, 8), "in")),
        [((6.6, 6.6, 6.6), (7.4, 7.4, 7.4)), ((7, 7, 7), (2, 7, 7)), ((2, 7, 7), (12, 7, 7)),
         ((2, 2, 2), (12, 2, 12)), ((2, 9.8, 7), (12, 10.2, 7))], False),
    "cavity face on the outer wall": (
        shells_mesh(((0, 0, 0), (10, 10, 10)), ((0, 2, 2), (8, 8, 8), "in")),
        [((1, 4, 4), (7, 6, 6)), ((1, 5, 5), (-3, 5, 5)), ((4, 5, 5), (12, 5, 5))], False),
    "two solids in one mesh": (
        shells_mesh(((0, 0, 0), (4, 10, 10)), ((8, 0, 0), (12, 10, 10))),
        [((6, 2, 2), (6, 8, 8)), ((-2, 5, 5), (6, 5, 5)), ((-2, 5, 5), (14, 5, 5))], False),
    "L-shaped shell with a convex cavity": (
        _l_room(), [((2.5, 6, 3), (2.5, 16, 7)), ((2.5, 11, 5), (-3, 11, 5)),
                    ((2.5, 11, 5), (12, 3, 5))], False),
    "inverted single shell": (
        shells_mesh(((4, 4, 0), (8, 8, 10), "in")), [((2, 6, 5), (10, 6, 5)),
                                                     ((2, 2, 5), (10, 10, 5))], False),
    "inverted shell beside a larger box (w = -1 is solid)": (
        shells_mesh(((4, 4, 0), (8, 8, 10), "in"), ((20, 20, 0), (30, 30, 10))),
        [((2, 6, 5), (10, 6, 5)), ((6, 6, 5), (6, 6, 12)), ((10, 10, 5), (18, 18, 5))], False),
    "two boxes sharing a face": (
        shells_mesh(((0, 0, 0), (5, 10, 10)), ((5, 0, 0), (10, 10, 10))),
        [((-2, 5, 5), (12, 5, 5)), ((-2, 5, 5), (-2, 5, 12))], False),
    "a box and its own inverse (a surface)": (
        shells_mesh(((4, 4, 0), (8, 8, 10)), ((4, 4, 0), (8, 8, 10), "in")),
        [((5, 5, 3), (7, 7, 7)), ((6, 6, 5), (12, 6, 5))], False),
    "1 mm walls": (
        shells_mesh(((0, 0, 0), (10, 10, 10)), ((0.001, 0.001, 0.001), (9.999, 9.999, 9.999), "in")),
        [((2, 2, 2), (8, 8, 8)), ((5, 5, 5), (12, 5, 5)), ((-2, 5, 5), (12, 5, 5))], False),
    "box poking from the wall into the cavity": (
        shells_mesh(((0, 0, 0), (10, 10, 10)), ((2, 2, 2), (8, 8, 8), "in"),
                    ((6, 4, 4), (12, 6, 6))),
        [((7, 5, 3), (7, 5, 7)), ((3, 5, 5), (7, 3, 5)), ((7, 3, 5), (7, 7, 5)),
         ((7, 6.2, 3), (7, 5.8, 7))], False),
    "solid in a cavity in a solid, rotated, scaled, shifted": (
        ("mesh", _move(_NV), _NF), [(IN_CAV[0], IN_CAV[1]), (IN_CAV[2], IN_CAV[3]),
                                    (IN_CAV[0], IN_CAV[4]), (IN_CAV[0], (15, 6, 6)), GRAZE], True),
}  # fmt: skip
CAVITY_WORLDS = [
    n for n in ATTACKS if n.startswith(("solid in", "hollow", "cavity", "1 mm", "box p"))
]


def _truth(w: World) -> Truth:
    return Truth(np.asarray(w.vertices)[np.asarray(w.faces)])


def _samples(a, b, rng, n: int = 200):
    """n random segments between the boxes plus the 64 corner segments."""
    pa = np.r_[
        rng.uniform(a.lo_arr, a.hi_arr, (n, 3)), np.repeat(corners3(a.lo_arr, a.hi_arr), 8, 0)
    ]
    pb = np.r_[
        rng.uniform(b.lo_arr, b.hi_arr, (n, 3)), np.tile(corners3(b.lo_arr, b.hi_arr), (8, 1))
    ]
    return pa, pb


def _contradiction(status: Status, blocked: np.ndarray) -> bool:
    return (status is Status.OCCLUDED and not blocked.all()) or (
        status is Status.FULL and bool(blocked.any())
    )


def _pairs(name, w, truth, rng, n_random: int = 2):
    """The attack's hand-chosen pairs plus random small boxes centred in free space."""
    mesh, centres, moved = ATTACKS[name]
    out = [(_box(p, moved=moved), _box(q, moved=moved)) for p, q in centres]
    lo, hi = np.asarray(w.vertices).min(0) - 2, np.asarray(w.vertices).max(0) + 2
    while len(out) < len(centres) + n_random:
        c = [rng.uniform(lo, hi) for _ in range(2)]
        if not any(truth.inside(x) for x in c):
            out.append(tuple(_box(x, h=rng.uniform(0.1, 0.6)) for x in c))
    return out


@pytest.mark.parametrize("name", list(ATTACKS))
def test_labels_of_both_methods_and_check_against_exact_truth(name):
    w = world([ATTACKS[name][0]], bounds=BOUNDS)
    truth = _truth(w)
    rng = np.random.default_rng(zlib.crc32(name.encode()))
    decided = 0
    for a, b in _pairs(name, w, truth, rng):
        blocked = truth.blocked(*_samples(a, b, rng))
        for method in ("fast", "paper"):
            lab = label_pair(w, a, b, method=method)
            assert not _contradiction(lab.status, blocked), (method, lab, a, b, blocked.mean())
            if lab.status in (Status.FULL, Status.OCCLUDED):
                decided += 1
                assert verify_label(w, a, b, label=lab), (
                    method,
                    lab,
                    a,
                    b,
                )  # a true label re-proves
            if lab.status is Status.PARTIAL:
                assert verify_label(w, a, b, label=lab)
        for status in (Status.FULL, Status.OCCLUDED):  # check refutes what truth refutes
            if _contradiction(status, blocked):
                assert not verify_label(w, a, b, label=Label(status=status, proof="claimed")), (
                    status
                )
    assert decided, name


# ---------------------------------------------------------------- the pieces themselves


def _points_in(piece: ConvexPiece, rng, n: int) -> np.ndarray:
    lo, hi = piece.vertices.min(0), piece.vertices.max(0)
    x = lo + rng.random((40 * n, 3)) * (hi - lo)
    return x[np.all(x @ piece.planes[:, :3].T < piece.planes[:, 3] - 1e-9, axis=1)][:n]


def _random_nest(rng) -> list:
    """Boxes nested in boxes with random orientation, some overlapping or touching."""
    parts = []
    for _ in range(rng.integers(1, 3)):
        lo, size = rng.uniform(0, 12, 3), rng.uniform(5, 10, 3)
        for _ in range(rng.integers(1, 4)):
            parts.append((lo, lo + size, "in") if rng.random() < 0.5 else (lo, lo + size))
            m = rng.uniform(0.1, 0.3) * size
            lo, size = lo + m * rng.uniform(0, 1.2), size - 2 * m
    return parts


def test_every_piece_lies_in_the_solid_by_exact_winding():
    """convex_components on moved random nests: points strictly inside every piece are inside
    the solid by exact ray crossings (no World, no float winding)."""
    rng = np.random.default_rng(13)
    kept = dropped = 0
    for _ in range(12):
        _, v, f = shells_mesh(*_random_nest(rng))
        w = world([("mesh", _move(v), f)], bounds=BOUNDS)
        truth = _truth(w)
        pieces = convex_components(w.solids[0])
        kept += len(pieces)
        dropped += len(shells(w.solids[0].faces)) - len(pieces)
        for p in pieces:
            x = _points_in(p, rng, 8)
            assert len(x) and all(truth.inside(y) for y in x), p
    assert kept > 10 and dropped > 10, (kept, dropped)


def test_checker_certificates_lie_in_the_solid_by_exact_winding():
    """The checker's own shell certificates (Solids.shell_in_solid) on the same kind of nests."""
    rng = np.random.default_rng(14)
    certified = 0
    for _ in range(12):
        _, v, f = shells_mesh(*_random_nest(rng))
        w = world([("mesh", _move(v), f)], bounds=BOUNDS)
        truth, data = _truth(w), recheck.solids(w)
        for k, (planes, *_rest) in enumerate(data.shells):
            if data.shell_in_solid(k):
                certified += 1
                piece = ConvexPiece(
                    vertices=data.tris[_rest[3]].reshape(-1, 3), planes=planes, solid=0
                )
                assert all(truth.inside(y) for y in _points_in(piece, rng, 12))
    assert certified > 5, certified


# ---------------------------------------------------------------- check is independent


def _bbox_pieces(sol):
    """A deliberately wrong prover rule: every shell's bounding box is a solid piece (cavities
    and inverted shells included)."""
    out = []
    verts, faces = np.asarray(sol.vertices), np.asarray(sol.faces)
    for idx in shells(faces):
        v = verts[np.unique(faces[idx])]
        lo, hi = v.min(0), v.max(0)
        planes = np.c_[np.r_[-np.eye(3), np.eye(3)], np.r_[-lo, hi]]
        out.append(ConvexPiece(vertices=corners3(lo, hi), planes=planes, solid=sol.index))
    return out


@pytest.mark.parametrize("rule", [legacy_convex_components, _bbox_pieces])
def test_check_rejects_every_false_label_of_a_wrong_prover(rule, monkeypatch):
    monkeypatch.setattr(CONTEXT, "convex_components", rule)
    rng = np.random.default_rng(3)
    false = 0
    for name in CAVITY_WORLDS:
        w = world([ATTACKS[name][0]], bounds=BOUNDS)
        truth = _truth(w)
        for a, b in _pairs(name, w, truth, rng, n_random=1):
            blocked = truth.blocked(*_samples(a, b, rng, 100))
            for method in ("fast", "paper"):
                lab = label_pair(w, a, b, method=method)
                if _contradiction(lab.status, blocked):
                    false += 1
                    assert not verify_label(World(w.scene), a, b, label=lab), (name, method, lab)
    assert false >= 3, false  # the wrong rule does mislabel cavities


# ---------------------------------------------------------------- a true label check cannot re-prove


def curved_wall(r: float = 6.0, t: float = 0.05, theta: float = 1.0, n: int = 16):
    """A 5 cm wall bent on a 6 m radius about the vertical line x = 0, y = 20 (angles within
    ±theta), z in [0, 20]: one closed non-convex shell. A box near the axis and a box beyond
    the radius see each other only through it, and no plane section of their shaft lies in it.
    """
    ang = np.linspace(-theta, theta, n + 1)
    ring = [np.c_[rr * np.cos(ang), 20 + rr * np.sin(ang)] for rr in (r + t / 2, r - t / 2)]
    v = np.concatenate(ring)
    f = np.array(
        [q for i in range(n) for q in ([i, n + 1 + i, i + 1], [n + 1 + i, n + 2 + i, i + 1])]
    )
    m = trimesh.creation.extrude_triangulation(v, f, 20.0)
    assert m.is_watertight and m.volume > 0
    return ("mesh", m.vertices, m.faces)


WALL_A, WALL_B = B([0.5, 18.5, 8.5], [3.5, 21.5, 11.5]), B([10, 18.5, 8.5], [13, 21.5, 11.5])


def test_a_true_occluded_label_check_cannot_re_prove():
    """Confirmed: fast proves OCCLUDED (parity: the wall's front and back patches are crossed
    once each), truth agrees, and the re-proof finds no certificate (no convex shell, no plane
    section inside the bent wall): check would reject a true label. Within the default 1024
    leaves too (measured: False after ~5-14 s); 96 leaves here to keep the test fast."""
    w = world([curved_wall()], bounds=BOUNDS)
    rng = np.random.default_rng(0)
    assert _truth(w).blocked(*_samples(WALL_A, WALL_B, rng, 300)).all()
    lab = label_pair(w, WALL_A, WALL_B)
    assert (lab.status, lab.proof) == (Status.OCCLUDED, "parity")
    assert not recheck.occluded_again(w, WALL_A, WALL_B, budget=96)


def _wall_scene(formula: str, region: tuple, start=(1.2, 20.0, 10.0)):
    return dataclasses.replace(
        scene([curved_wall()], bounds=B([0, 0, 0], [40, 40, 20])),
        spec=Spec(formula=formula, horizon=1),
        robots=(Robot(name="x", start=start),),
        regions=(Region(name="R", box=B(*region)),),
        planner=PlannerOptions(max_depth=4),
    )


def test_solve_survives_a_label_check_cannot_re_prove(monkeypatch):
    """Formerly solve raised AssertionError ("planner produced a plan that fails validation").
    Now the unprovable labels are demoted to UNKNOWN and planning goes on: no exception, and
    any plan returned passes check."""
    monkeypatch.setattr(
        recheck, "occluded_again", functools.partial(recheck.occluded_again, budget=12)
    )
    sc = _wall_scene("G !visible(x, R)", ([10, 18.5, 8.5], [13, 21.5, 11.5]))
    msgs: list[str] = []
    res = solve_scene(sc, method="fast", workers=1, time_limit_s=60, progress=msgs.append)
    assert any("cannot re-prove" in m for m in msgs), msgs  # the path was taken
    assert isinstance(res, PlanResult) and res.status in ("found", "budget_exhausted"), res
    if res.status == "found":
        assert validate_plan(sc, res.to_json()) == []


def test_no_infeasible_after_setting_aside_a_full_label(monkeypatch):
    """A FULL label the checker rejects (simulated: full_again always False) is final at max
    depth, so after demoting it the planner must not claim "infeasible"."""
    monkeypatch.setattr(recheck, "full_again", lambda *a, **k: False)
    sc = _wall_scene("F visible(x, R)", ([0.5, 30, 8], [3.5, 33, 12]))
    msgs: list[str] = []
    res = solve_scene(sc, method="fast", workers=1, time_limit_s=60, progress=msgs.append)
    assert any("cannot re-prove" in m for m in msgs), msgs
    assert res.status == "budget_exhausted", (res.status, res.reason)
