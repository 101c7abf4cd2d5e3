"""A bucket grid over axis-aligned boxes: which boxes meet a query box, without testing all.

The boxes' extents are hashed into a grid of ``g`` buckets per axis over their joint bounds;
a box is listed in every bucket its extent touches. A query lists the buckets its own extent
touches and tests only the boxes listed there, exactly (the same comparisons as the
brute-force test over every box), so :meth:`BoxIndex.query` returns exactly the brute-force
answer, in ascending order. Why no meeting box is missed: bucket coordinates are
``clip(floor((v - origin) / size), 0, g - 1)``, monotone in v under floating-point rounding,
so two intervals that overlap on an axis get overlapping bucket ranges on it.
"""

from __future__ import annotations

import math

import numpy as np

MIN_BOXES = 2048  # fewer boxes: the brute-force test is as fast (measured)
PER_BUCKET = 8  # boxes per bucket aimed at (g = (n / PER_BUCKET) ** (1 / d), <= MAX_GRID)
MAX_GRID = 32
MAX_SPAN = 8  # a box touching more buckets than this on an axis is always tested


class BoxIndex:
    """Boxes ``lo[i]..hi[i]`` (arrays of shape (n, d)) and their bucket grid."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray) -> None:
        self.lo, self.hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        n = len(self.lo)
        self.g = 0
        if n < MIN_BOXES or self.lo.ndim != 2:
            return
        d = self.lo.shape[1]
        finite = np.isfinite(self.lo).all(axis=1) & np.isfinite(self.hi).all(axis=1)
        if not finite.any():
            return
        self.origin = self.lo[finite].min(axis=0)
        extent = self.hi[finite].max(axis=0) - self.origin
        self.g = int(min(MAX_GRID, max(2, (n / PER_BUCKET) ** (1.0 / d))))
        self.size = np.maximum(extent / self.g, 1e-9)
        self._o, self._z = self.origin.tolist(), self.size.tolist()
        self.weights = [self.g**a for a in range(d - 1, -1, -1)]  # row-major: last axis fastest
        b0, b1 = self._cells(self.lo), self._cells(self.hi)
        big = ~finite | (b1 - b0 + 1 > MAX_SPAN).any(axis=1)
        self.always = np.flatnonzero(big)
        ids, keys = [], []
        for i in np.flatnonzero(~big).tolist():
            ranges = [np.arange(b0[i, a], b1[i, a] + 1) * self.weights[a] for a in range(d)]
            key = ranges[0]
            for r in ranges[1:]:
                key = (key[:, None] + r[None, :]).ravel()
            keys.append(key)
            ids.append(np.full(key.shape, i))
        key = np.concatenate(keys) if keys else np.zeros(0, dtype=np.int64)
        order = np.argsort(key, kind="stable")
        self.members = (np.concatenate(ids) if ids else np.zeros(0, dtype=np.int64))[order]
        self.starts = np.searchsorted(key[order], np.arange(self.g**d + 1))

    def _cells(self, v: np.ndarray) -> np.ndarray:
        """Bucket coordinates of (m, d) points, clipped to the grid (monotone in v)."""
        f = np.floor((v - self.origin) / self.size)
        return np.clip(np.nan_to_num(f, nan=0.0), 0, self.g - 1).astype(np.int64)

    def _cell_list(self, v: np.ndarray) -> list[int]:
        """:meth:`_cells` of one finite point in Python floats (the same IEEE arithmetic;
        clipping before the floor gives clip(floor(x), 0, g - 1) for every x).
        """
        top = self.g - 1.0
        return [
            int(math.floor(min(max((x - o) / z, 0.0), top)))
            for x, o, z in zip(v.tolist(), self._o, self._z)
        ]

    def query(self, qlo: np.ndarray, qhi: np.ndarray, eps: float = 0.0) -> np.ndarray:
        """Ascending indices i with ``lo[i] <= qhi + eps`` and ``hi[i] >= qlo - eps`` on every
        axis (exactly the brute-force test's answer).
        """
        qlo = np.asarray(qlo, dtype=np.float64) - eps
        qhi = np.asarray(qhi, dtype=np.float64) + eps
        if self.g and np.all(qlo <= qhi):  # (an empty or NaN query: the brute-force test)
            c0, c1 = self._cell_list(qlo), self._cell_list(qhi)
            if math.prod(b - a + 1 for a, b in zip(c0, c1)) * 4 < self.g ** len(c0):
                s, w = self.starts, self.weights
                base = [0]  # keys of the runs along the last axis
                for a in range(len(c0) - 1):
                    base = [k + i * w[a] for k in base for i in range(c0[a], c1[a] + 1)]
                mark = np.zeros(len(self.lo), dtype=bool)
                mark[self.always] = True
                for k in base:
                    mark[self.members[s[k + c0[-1]] : s[k + c1[-1] + 1]]] = True
                cand = np.flatnonzero(mark)
                m = np.all((self.lo[cand] <= qhi) & (self.hi[cand] >= qlo), axis=1)
                return cand[m]
        return np.flatnonzero(np.all((self.lo <= qhi) & (self.hi >= qlo), axis=1))
