"""The compiled row loops (envs.kernels) equal the numpy forms they replaced, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from envs.kernels import (
    clip_finite,
    gather_clip,
    in_boxes,
    point_mass_acc,
    point_mass_move,
    reference_velocity,
)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b)))


def _dot(a, b):
    return np.add.reduce(a * b, axis=1)


@pytest.mark.parametrize("seed", range(4))
def test_reference_and_point_mass_steps_equal_their_numpy_forms(seed):
    rng = np.random.default_rng(seed)
    for _ in range(50):
        n, sc = int(rng.integers(1, 9)), 10.0 ** rng.uniform(-3, 1)
        rp, rv, ra = (rng.normal(0, sc, (n, 3)) for _ in range(3))
        v, here = rng.normal(0, sc, (n, 3)), rp + rng.normal(0, sc, (n, 3))
        dt, accel, leash = 1 / 48, 4.0, 0.5
        # the numpy form (envs.control.TeamReference.velocity before the kernels)
        dv = v - rv
        step = np.sqrt(_dot(dv, dv))
        big = step > accel * dt
        dv[big] *= (accel * dt / step[big])[:, None]
        acc, vel = dv / dt, rv + dv
        pos = rp + vel * dt
        off = pos - here
        dist = np.sqrt(_dot(off, off))
        far = dist > leash
        pos[far] = here[far] + off[far] * (leash / dist[far])[:, None]
        got = rp.copy(), rv.copy(), ra.copy()
        reference_velocity(*got, np.arange(n), v, here, dt, accel, leash)
        assert all(_same(w, g) for w, g in zip((pos, vel, acc), got))
        # the point-mass step (envs.kinematic before the kernels)
        p0, v0, gust = here.copy(), rng.normal(0, sc, (n, 3)), rng.normal(0, sc, (n, 3))
        gains = np.array([dt, 16.0, 8.0, 12.25])
        a = ra + 16.0 * (rp - p0) + 8.0 * (rv - v0) + gust
        norm = np.sqrt(np.einsum("ij,ij->i", a, a))
        big = norm > 12.25
        a[big] *= (12.25 / norm[big])[:, None]
        v1 = v0 + dt * a
        p1 = p0 + dt * v1
        acc_k = np.empty((n, 3))
        point_mass_acc(rp, rv, ra, p0, v0, np.arange(n), gust, gains, acc_k)
        pos_k, vel_k, prev = p0.copy(), v0.copy(), np.empty((n, 3))
        norm_k = np.sqrt(np.einsum("ij,ij->i", acc_k, acc_k))
        closest = point_mass_move(pos_k, vel_k, np.arange(n), acc_k, norm_k, prev, gains)
        assert _same(pos_k, p1) and _same(vel_k, v1) and _same(prev, p0)
        pairs = [np.sum((p1[i] - p1[j]) ** 2) for i in range(n) for j in range(i + 1, n)]
        assert closest == pytest.approx(min(pairs, default=np.inf), rel=1e-12)


def test_clip_gather_and_box_tests_equal_their_numpy_forms():
    rng = np.random.default_rng(9)
    low, high = np.full(3, -2.0, np.float32), np.full(3, 2.0, np.float32)
    a = rng.normal(0, 3, (5, 3))
    want = np.minimum(np.maximum(a, low), high)
    assert clip_finite(a, low, high) and _same(a, want)
    bad = a.copy()
    bad[2, 1] = np.nan
    assert not clip_finite(bad, low, high) and np.isnan(bad[2, 1])
    source = rng.normal(0, 1e3, 50)
    source[7] = np.nan
    idx = rng.integers(0, 50, (4, 20))
    lo, hi = rng.normal(-1, 1, (4, 20)).astype(np.float32), rng.normal(1, 1, (4, 20)).astype(
        np.float32
    )
    out = np.empty((4, 20), np.float32)
    gather_clip(source, idx, lo, hi, out)
    want = np.minimum(np.maximum(source[idx].astype(np.float32), lo), hi)
    assert np.array_equal(out, want, equal_nan=True)
    q = rng.uniform(0, 1, (6, 3))
    blo, bhi = q - rng.uniform(-0.1, 0.5, (6, 3)), q + rng.uniform(-0.1, 0.5, (6, 3))
    blo[4] = np.nan  # no box
    flag = np.array([True, True, False, True, True, True])
    inside = np.empty(6, bool)
    every = in_boxes(q, blo, bhi, flag, inside)
    want = ((q >= blo) & (q <= bhi)).all(axis=1)
    assert np.array_equal(inside, want) and every == bool((want & flag).all())
    assert in_boxes(q, q, q, np.ones(6, bool), inside) and inside.all()  # closed boxes
