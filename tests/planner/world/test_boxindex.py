"""planner.core.boxindex.BoxIndex against the brute-force box-overlap test it replaces."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core import boxindex
from planner.core.boxindex import BoxIndex


def brute(lo, hi, qlo, qhi, eps):
    return np.flatnonzero(np.all((lo <= qhi + eps) & (hi >= qlo - eps), axis=1))


def random_boxes(rng, n, *, spread=400.0):
    """Mostly small boxes, some long ones, some degenerate (points, flat), some touching."""
    c = rng.uniform(-10.0, spread, (n, 3))
    size = rng.exponential(3.0, (n, 3))
    size[rng.random(n) < 0.05] *= 60.0  # long walls and the like
    size[rng.random(n) < 0.05] = 0.0  # points
    lo = np.round(c, 1)
    return lo, lo + np.round(size, 1)


@pytest.mark.parametrize("seed", range(6))
def test_query_equals_the_brute_force_test(seed, monkeypatch):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(300, 3000)) if seed < 4 else int(rng.integers(5000, 9000))
    monkeypatch.setattr(boxindex, "MIN_BOXES", 256)  # the grid on small sets too
    lo, hi = random_boxes(rng, n)
    if seed % 2:  # unbounded and NaN boxes are always tested
        lo[:3, 0], hi[3:5, 1], lo[5, 2] = -np.inf, np.inf, np.nan
    idx = BoxIndex(lo, hi)
    assert idx.g > 0  # the grid is in use
    for _ in range(300):
        qlo = np.round(rng.uniform(-20.0, 420.0, 3), 1)
        qhi = qlo + np.round(rng.exponential(rng.choice([1.0, 10.0, 100.0]), 3), 1)
        if rng.random() < 0.2:  # a query touching box faces exactly
            k = int(rng.integers(n))
            qlo, qhi = hi[k].copy(), hi[k] + 1.0
        if rng.random() < 0.1:  # an inverted query (lo > hi on an axis)
            qlo, qhi = qhi.copy(), qlo.copy()
        eps = float(rng.choice([0.0, 1e-9, 0.5]))
        got = idx.query(qlo, qhi, eps)
        want = brute(lo, hi, qlo, qhi, eps)
        assert got.dtype.kind == "i"
        np.testing.assert_array_equal(got, want)


def test_small_sets_and_flat_worlds_fall_back_to_the_brute_force_test():
    rng = np.random.default_rng(9)
    for n in (0, 1, 50):
        lo, hi = random_boxes(rng, n)
        idx = BoxIndex(lo, hi)
        q = (np.zeros(3), np.full(3, 200.0))
        np.testing.assert_array_equal(idx.query(*q), brute(lo, hi, *q, 0.0))
    lo, hi = random_boxes(rng, 1000)
    lo[:, 0] = hi[:, 0] = 5.0  # every box in one x plane: zero extent on an axis
    idx = BoxIndex(lo, hi)
    for qx in (4.0, 5.0, 6.0):
        q = (np.array([qx, 0.0, 0.0]), np.array([qx, 100.0, 100.0]))
        np.testing.assert_array_equal(idx.query(*q), brute(lo, hi, *q, 0.0))
