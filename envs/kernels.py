"""Compiled (numba) row loops of the team's per-step arithmetic, one call per control step.

A team of a few drones is a handful of (n, 3) arrays: numpy spends its time in call
overhead there, not in arithmetic. These loops do the same float64 operations in the same
order as the numpy forms they replaced (sums of three products left to right, as
``np.add.reduce`` and ``np.einsum`` sum them; no fused multiply-add: numba compiles without
fast-math), so the rollouts are bit-identical. Compiled at first use and cached on disk
(``cache=True``: the next process loads them).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def reference_velocity(  # noqa: PLR0917 - a compiled kernel: positional arrays
    ref_pos, ref_vel, ref_acc, rows, v, drone_pos, dt, accel, leash
):  # pragma: no cover - compiled
    """:meth:`envs.control.TeamReference.velocity` of rows ``rows`` (int64), in place."""
    limit = accel * dt
    d, p = np.empty(3), np.empty(3)
    for k in range(rows.shape[0]):
        r = rows[k]
        for j in range(3):
            d[j] = v[k, j] - ref_vel[r, j]
        step = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if step > limit:
            s = limit / step
            for j in range(3):
                d[j] *= s
        for j in range(3):
            ref_acc[r, j] = d[j] / dt
            ref_vel[r, j] = ref_vel[r, j] + d[j]
            p[j] = ref_pos[r, j] + ref_vel[r, j] * dt
            d[j] = p[j] - drone_pos[k, j]  # now the offset from the drone
        dist = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        if dist > leash:
            s = leash / dist
            for j in range(3):
                p[j] = drone_pos[k, j] + d[j] * s
        for j in range(3):
            ref_pos[r, j] = p[j]


@njit(cache=True)
def point_mass_acc(  # noqa: PLR0917 - a compiled kernel: positional arrays
    ref_pos, ref_vel, ref_acc, pos, vel, rows, gust, gains
):  # pragma: no cover - compiled
    """(m, 3) commanded accelerations of rows ``rows`` (:mod:`envs.kinematic`), before the
    bound: ``(ref_acc + KP (ref_pos - pos) + KD (ref_vel - vel)) + gust``; ``gains`` is
    (h, KP, KD, A_MAX).
    """
    kp, kd = gains[1], gains[2]
    m = rows.shape[0]
    acc = np.empty((m, 3))
    for k in range(m):
        r = rows[k]
        for j in range(3):
            acc[k, j] = (ref_acc[r, j] + kp * (ref_pos[r, j] - pos[r, j])
                         + kd * (ref_vel[r, j] - vel[r, j])) + gust[k, j]
    return acc


@njit(cache=True)
def point_mass_move(  # noqa: PLR0917 - a compiled kernel: positional arrays
    pos, vel, rows, acc, norm, prev, gains
):  # pragma: no cover - compiled
    """Bound the accelerations ``acc`` (their norms ``norm``, from ``np.einsum`` as before:
    it may fuse multiply-adds) by A_MAX and integrate rows ``rows`` in place; ``prev``
    receives their positions before the step.

    Returns:
        the smallest squared distance between two of the rows' new positions, summed here
        (inf for fewer than two rows): a pre-test only, to within rounding.
    """
    h, amax = gains[0], gains[3]
    m = rows.shape[0]
    for k in range(m):
        r = rows[k]
        s = amax / norm[k] if norm[k] > amax else 1.0
        for j in range(3):
            a = acc[k, j] * s if norm[k] > amax else acc[k, j]
            prev[k, j] = pos[r, j]
            vel[r, j] = vel[r, j] + h * a
            pos[r, j] = pos[r, j] + h * vel[r, j]
    best = np.inf
    for k in range(m):
        for q in range(k + 1, m):
            d2 = 0.0
            for j in range(3):
                e = pos[rows[k], j] - pos[rows[q], j]
                d2 += e * e
            best = min(best, d2)
    return best
