"""Soundness of both labelling methods against dense segment sampling on seeded random worlds.

Truth: a label is violated when a sampled segment contradicts it, confirmed by the exact float64
``World.segment_blocked`` (the batched cast only pre-selects the contradicting samples):
FULL with a blocked sample, OCCLUDED with a free sample; every PARTIAL witness is re-verified.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner.visibility import Status, label_pair, verify_label
from planner.visibility.witness import verify_blocked_segment, verify_free_segment
from planner.world import Occupancy
from tests.planner.visibility.worlds import (
    B,
    box_mesh,
    icosphere_mesh,
    l_prism_mesh,
    shells_mesh,
    world,
)

SAMPLES = 256


def random_world(kind: str, rng: np.random.Generator):
    obs = []
    if kind == "boxes":
        for _ in range(rng.integers(3, 9)):
            lo = rng.uniform([0, 0, 0], [36, 36, 12])
            obs.append(B(lo, lo + rng.uniform([0.5, 0.5, 1], [8, 8, 10])))
    elif kind == "walls":  # thin 0.2 m walls with slits
        for _ in range(rng.integers(2, 5)):
            x = rng.uniform(6, 34)
            gap = rng.uniform(8, 32)
            w = rng.uniform(0.1, 1.0)
            obs.append(B([x - 0.1, 0, 0], [x + 0.1, gap - w / 2, 20]))
            obs.append(B([x - 0.1, gap + w / 2, 0], [x + 0.1, 40, 20]))
    elif kind == "terrain":
        n = int(rng.integers(6, 14))
        h = rng.uniform(0, 9, (n, n))
        h = (h + np.roll(h, 1, 0) + np.roll(h, 1, 1)) / 3.0
        obs.append(("heights", [0, 0], [40, 40], h))
        lo = rng.uniform([0, 0, 0], [34, 34, 4])
        obs.append(B(lo, lo + rng.uniform([1, 1, 4], [6, 6, 12])))
    elif kind == "meshes":
        for _ in range(rng.integers(2, 5)):
            c = rng.uniform([5, 5, 3], [35, 35, 15])
            u = rng.random()
            if u < 0.35:
                obs.append(icosphere_mesh(c, rng.uniform(1.5, 5), 1))
            elif u < 0.7:
                obs.append(
                    l_prism_mesh(
                        c - 4, rng.uniform(4, 12), rng.uniform(3, 12), angle=rng.uniform(0, 6.3)
                    )
                )
            else:
                half = rng.uniform(0.5, 4, 3)
                obs.append(box_mesh(c - half, c + half))
        lo = rng.uniform([0, 0, 0], [34, 34, 6])
        obs.append(B(lo, lo + rng.uniform([0.2, 1, 2], [4, 6, 10])))
    elif kind == "shells":  # a room (cavity, blocks inside) and a mesh of nested shells
        lo = rng.uniform([1, 1, 0], [8, 8, 1])
        hi = lo + rng.uniform([22, 22, 13], [30, 30, 18])
        wall = rng.uniform(0.5, 2.5)
        parts = [(lo, hi), (lo + wall, hi - wall, "in")]
        for _ in range(rng.integers(0, 3)):  # blocks: shells nested in the cavity, or boxes
            c = rng.uniform(lo + wall + 3, hi - wall - 3)
            half = rng.uniform([0.5, 0.5, 1], [3, 3, 5])
            blo, bhi = np.maximum(c - half, lo + wall), np.minimum(c + half, hi - wall)
            if rng.random() < 0.5:
                parts.append((blo, bhi))
            else:
                obs.append(B(blo, bhi))
        obs.append(shells_mesh(*parts))
        c = rng.uniform([4, 4, 4], [36, 36, 16])
        size = rng.uniform(2, 6)
        obs.append(shells_mesh((c - size, c + size), (c - size / 2, c + size / 2, "in"),
                               (c - size / 4, c + size / 4), (c + 2 * size, c + 3 * size)))  # fmt: skip
    elif kind == "2d":
        for _ in range(rng.integers(2, 7)):
            lo = rng.uniform([0, 0], [36, 36])
            obs.append(B(lo, lo + rng.uniform([0.2, 0.2], [8, 8])))
        return world(obs, dims=2)
    return world(obs)


def random_box(rng: np.random.Generator, dims: int):
    top = np.array([40, 40, 20][:dims], float)
    size = rng.uniform(0.3, 6, dims) * (rng.random(dims) < 0.95)  # a few flat boxes
    lo = rng.uniform(0, 1, dims) * (top - size)
    return B(lo, lo + size)


def random_pair(w, rng: np.random.Generator, kind: str = ""):
    """Half uniform boxes, half small boxes on opposite sides of an obstacle (occlusion-rich);
    in shell worlds also pairs inside a mesh's bounds (in and around its cavities)."""
    d = w.dimensions
    if kind == "shells" and rng.random() < 0.4:
        s = w.solids[-2 if rng.random() < 0.7 else -1]
        lo, hi = s.lo + 0.1 * (s.hi - s.lo), s.hi - 0.1 * (s.hi - s.lo)
        out = []
        for _ in range(2):
            size = rng.uniform(0.2, 3, 3)
            c = rng.uniform(lo, hi)
            out.append(B(c - size / 2, c + size / 2))
        return out[0], out[1]
    if rng.random() < 0.5 or not w.solids:
        return random_box(rng, d), random_box(rng, d)
    s = w.solids[int(rng.integers(len(w.solids)))]
    c = ((s.lo + s.hi) / 2)[:d]
    top = np.array([40, 40, 20][:d], float)
    if s.kind == "heightmap":  # low boxes over and under the ground
        c = rng.uniform(0, 1, d) * top
        c[-1] = rng.uniform(0, 8) if d == 3 else c[-1]
    u = rng.normal(size=d)
    u /= np.linalg.norm(u)
    r = rng.uniform(3, 15)
    out = []
    for sign in (-1, 1):
        size = rng.uniform(0.2, 3, d)
        lo = np.clip(c + sign * r * u - size / 2, 0, top - size)
        out.append(B(lo, lo + size))
    return out[0], out[1]


def violations(w, a, b, lab, rng) -> list[str]:
    out: list[str] = []
    d = a.dims
    p = a.lo_arr + rng.random((SAMPLES, d)) * a.size
    q = b.lo_arr + rng.random((SAMPLES, d)) * b.size
    # corners too: axis-aligned worlds hide their grazing cases there
    ca, cb = a.corners(), b.corners()
    p = np.concatenate([p, np.repeat(ca, len(cb), 0)])
    q = np.concatenate([q, np.tile(cb, (len(ca), 1))])
    fast = w.segments_blocked(p, q)
    if lab.status is Status.FULL:
        for i in np.flatnonzero(fast):
            if w.segment_blocked(p[i], q[i]):
                out.append(f"FULL but blocked {p[i]} -> {q[i]}")
                break
    elif lab.status is Status.OCCLUDED:
        for i in np.flatnonzero(~fast):
            if not w.segment_blocked(p[i], q[i]):
                out.append(f"OCCLUDED ({lab.proof}) but free {p[i]} -> {q[i]}")
                break
    elif lab.status is Status.PARTIAL:
        if not (
            verify_free_segment(w, a, b, seg=lab.free_segment)
            and verify_blocked_segment(w, a, b, seg=lab.blocked_segment)
        ):
            out.append("PARTIAL witness does not verify")
        if w.segment_blocked(*lab.free_segment) or not w.segment_blocked(*lab.blocked_segment):
            out.append("PARTIAL witness contradicts segment_blocked")
    # check must re-prove every label a plan can hold (a robot's cell is always free)
    if not verify_label(w, a, b, label=lab) and (
        lab.status is not Status.OCCLUDED or _plan_like(w, a, b)
    ):
        out.append(f"verify_label rejects {lab}")
    return out


def _plan_like(w, a, b) -> bool:
    """A pair a plan's certificate can hold: one of the boxes is free (a robot's cell)."""
    return Occupancy.FREE in (w.box_occupancy(a), w.box_occupancy(b))


KINDS = ["boxes", "walls", "terrain", "meshes", "2d", "shells"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_fast_method_is_sound(kind):
    rng = np.random.default_rng(KINDS.index(kind) + 11)
    bad, counts = [], {s: 0 for s in Status}
    for _ in range(10):  # worlds
        w = random_world(kind, rng)
        for _ in range(52):  # pairs per world
            a, b = random_pair(w, rng, kind)
            lab = label_pair(w, a, b, seed=int(rng.integers(1 << 30)))
            counts[lab.status] += 1
            bad += [f"{kind} {a} {b}: {v}" for v in violations(w, a, b, lab, rng)]
    assert not bad, bad[:5]
    # the method decides most pairs, and every status occurs in these worlds
    assert counts[Status.UNKNOWN] <= 0.1 * sum(counts.values()), counts
    assert counts[Status.OCCLUDED] > 0 and counts[Status.PARTIAL] > 0, counts


@pytest.mark.slow
@pytest.mark.parametrize("kind", KINDS)
def test_paper_method_is_sound_and_agrees(kind):
    rng = np.random.default_rng(KINDS.index(kind) + 101)
    bad, counts, disagree = [], {s: 0 for s in Status}, []
    decided = (Status.FULL, Status.OCCLUDED, Status.PARTIAL)
    for _ in range(4):
        w = random_world(kind, rng)
        for _ in range(25 if kind != "terrain" else 10):
            a, b = random_pair(w, rng, kind)
            lab = label_pair(w, a, b, method="paper", budget=16)
            counts[lab.status] += 1
            bad += [f"{kind} {a} {b}: {v}" for v in violations(w, a, b, lab, rng)]
            ref = label_pair(w, a, b)
            if lab.status in decided and ref.status in decided and lab.status != ref.status:
                disagree.append((a, b, lab, ref))
    assert not bad, bad[:5]
    assert not disagree, disagree[:3]
    assert counts[Status.OCCLUDED] > 0, counts
