"""Compiled (numba) row loops of the team's per-step arithmetic: one call instead of a few
dozen numpy calls on (n, 3) arrays, where numpy spends its time in call overhead.

Each loop does the float64 operations of the numpy form it replaced in the same order
(sums of three products left to right, as ``np.add.reduce`` sums them; numba compiles
without fast-math, so no fused multiply-adds), so the rollouts are bit-identical; the
norms that were ``np.einsum`` (which may fuse multiply-adds) are still computed by it.
Compiled at first use and cached on disk (``cache=True``: later processes load them).
"""

# ruff: noqa: PLR0917 - compiled kernels take positional arrays (numba has no keyword-only)
from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def reference_velocity(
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
def point_mass_acc(
    ref_pos, ref_vel, ref_acc, pos, vel, rows, gust, gains, acc
):  # pragma: no cover - compiled
    """Commanded accelerations of rows ``rows`` before the bound, into (m, 3) ``acc``.

    ``(ref_acc + KP (ref_pos - pos) + KD (ref_vel - vel)) + gust`` (:mod:`envs.kinematic`);
    ``gains`` is (h, KP, KD, A_MAX). Arrays are passed in, not returned: boxing a new
    array costs more than the loop.
    """
    kp, kd = gains[1], gains[2]
    m = rows.shape[0]
    for k in range(m):
        r = rows[k]
        for j in range(3):
            acc[k, j] = (ref_acc[r, j] + kp * (ref_pos[r, j] - pos[r, j])
                         + kd * (ref_vel[r, j] - vel[r, j])) + gust[k, j]


@njit(cache=True)
def point_mass_move(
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


@njit(cache=True)
def kinematic_step(
    ref_pos, ref_vel, ref_acc, pos, vel, rows, v, gust, k, prev, acc, clear_lo, clear_hi,
    clear_in,
):  # pragma: no cover - compiled
    """One point-mass step of rows ``rows`` (:meth:`envs.kinematic.KinematicEngine.step`):
    ``prev`` gets their positions, the references go towards velocities ``v`` (m, 3)
    (:func:`reference_velocity`; ``v`` without rows: they were moved already), ``acc`` gets
    the accelerations (:func:`point_mass_acc`); unless one may reach A_MAX (a squared norm
    summed here not below ``k[7]``: its bound needs the ``np.einsum`` norm), the rows move
    (:func:`point_mass_move`, every norm below A_MAX) and the new positions are tested
    against their clear boxes (:func:`in_boxes`). ``k``: dt, accel, leash (the reference),
    h, KP, KD, A_MAX, the squared-norm bound, the touching bound.

    Returns:
        -1 when nothing moved (a norm is needed), else 1 if two drones may touch (the
        closest pair within ``k[8]``) plus 2 if a drone's end is not in its clear box.
    """
    m, d = rows.shape[0], clear_lo.shape[1]
    for i in range(m):
        for j in range(3):
            prev[i, j] = pos[rows[i], j]
    if v.shape[0] > 0:
        reference_velocity(ref_pos, ref_vel, ref_acc, rows, v, prev, k[0], k[1], k[2])
    gains = k[3:7]
    point_mass_acc(ref_pos, ref_vel, ref_acc, pos, vel, rows, gust, gains, acc)
    for i in range(m):
        if not acc[i, 0] * acc[i, 0] + acc[i, 1] * acc[i, 1] + acc[i, 2] * acc[i, 2] < k[7]:
            return -1
    closest = point_mass_move(pos, vel, rows, acc, np.zeros(m), prev, gains)
    status = 1 if closest <= k[8] else 0
    q, lo, hi = np.empty((m, d)), np.empty((m, d)), np.empty((m, d))
    flag, inside = np.empty(m, dtype=np.bool_), np.empty(m, dtype=np.bool_)
    for i in range(m):
        r = rows[i]
        flag[i] = clear_in[r]
        for j in range(d):
            q[i, j], lo[i, j], hi[i, j] = pos[r, j], clear_lo[r, j], clear_hi[r, j]
    if not in_boxes(q, lo, hi, flag, inside):
        status += 2
    return status


@njit(cache=True)
def clip_finite(a, low, high):  # pragma: no cover - compiled
    """Clip (m, k) ``a`` into ``[low, high]`` ((k,) bounds) in place if every value is
    finite (as ``np.minimum(np.maximum(a, low), high)``); returns whether they all are.
    """
    m, k = a.shape
    for i in range(m):
        for j in range(k):
            if not np.isfinite(a[i, j]):
                return False
    for i in range(m):
        for j in range(k):
            if a[i, j] < low[j]:
                a[i, j] = low[j]
            if a[i, j] > high[j]:
                a[i, j] = high[j]
    return True


@njit(cache=True)
def gather_clip(source, idx, low, high, out):  # pragma: no cover - compiled
    """Into (m, k) float32 ``out``: ``source[idx]`` clipped into ``[low, high]`` ((m, k)
    float32), as ``np.minimum(np.maximum(source[idx].astype(np.float32), low), high)``.
    """
    m, k = idx.shape
    for i in range(m):
        for j in range(k):
            v = np.float32(source[idx[i, j]])
            if v < low[i, j]:
                v = low[i, j]
            if v > high[i, j]:
                v = high[i, j]
            out[i, j] = v


@njit(cache=True)
def team_gather_clip(pos, vel, quat, ang, flags, idx, low, high, out):  # pragma: no cover
    """:func:`gather_clip` from the source vector of :mod:`envs.team_obs`: the team's state
    arrays and the flags, each flattened, one after the other (``np.concatenate(...,
    axis=None)``'s order).
    """
    source = np.empty(pos.size + vel.size + quat.size + ang.size + flags.size)
    at = _put(source, 0, pos)
    at = _put(source, at, vel)
    at = _put(source, at, quat)
    at = _put(source, at, ang)
    _put(source, at, flags)
    gather_clip(source, idx, low, high, out)


@njit(cache=True)
def _put(source, at, a):  # pragma: no cover - compiled
    """Copy ``a`` (flattened in C order) into ``source`` from ``at``; returns where it ends."""
    for x in a.flat:
        source[at] = x
        at += 1
    return at


@njit(cache=True)
def in_boxes(q, lo, hi, flag, inside):  # pragma: no cover - compiled
    """``inside[i]``: row i of ``q`` lies in the closed box ``(lo[i], hi[i])`` (NaN: no box);
    returns whether every row does and has ``flag[i]``.
    """
    every = True
    for i in range(q.shape[0]):
        ok = True
        for j in range(q.shape[1]):
            if not (q[i, j] >= lo[i, j] and q[i, j] <= hi[i, j]):
                ok = False
        inside[i] = ok
        every = every and ok and flag[i]
    return every


@njit(cache=True)
def pid_position(
    ref_pos, ref_vel, ref_acc, rows, pos, vel, rot, int_pos, k, base_pwm, target_rot
):  # pragma: no cover - compiled
    """The position loop of :meth:`envs.control.TeamPID.compute` for rows ``rows``: the
    position integrals (in place), and into ``base_pwm`` (m,) and ``target_rot`` (m, 3, 3)
    the collective PWM and the target attitude (columns x, y, z). ``k``: the constants
    (P, I, D, integral limit (3 each), dt, G m, the least thrust, tan of the tilt limit,
    m, 4 KF, PWM-to-rpm constant and scale).
    """
    dt, gm, least, tan_tilt, mass, kf4, const, scale = k[12:20]
    t, z, y = np.empty(3), np.empty(3), np.empty(3)
    for i in range(rows.shape[0]):
        r = rows[i]
        for j in range(3):
            pe = ref_pos[r, j] - pos[i, j]
            ve = ref_vel[r, j] - vel[i, j]
            ip = int_pos[r, j] + pe * dt
            if ip < -k[9 + j]:
                ip = -k[9 + j]
            if ip > k[9 + j]:
                ip = k[9 + j]
            int_pos[r, j] = ip
            t[j] = k[j] * pe + k[3 + j] * ip + k[6 + j] * ve
        t[2] += gm
        for j in range(3):
            t[j] += mass * ref_acc[r, j]
        t[2] = max(t[2], least)
        horiz = np.hypot(t[0], t[1])
        max_h = tan_tilt * t[2]
        if horiz > max_h:
            s = max_h / horiz
            t[0] *= s
            t[1] *= s
        scalar = max(0.0, t[0] * rot[i, 0, 2] + t[1] * rot[i, 1, 2] + t[2] * rot[i, 2, 2])
        base_pwm[i] = (np.sqrt(scalar / kf4) - const) / scale
        norm = np.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
        for j in range(3):
            z[j] = t[j] / norm
        # y = z x (1, 0, 0), x = y x z (component k: a[k+1] b[k+2] - a[k+2] b[k+1]; the products
        # by 0 and 1 kept, as the numpy form had them)
        y[0] = z[1] * 0.0 - z[2] * 0.0
        y[1] = z[2] * 1.0 - z[0] * 0.0
        y[2] = z[0] * 0.0 - z[1] * 1.0
        norm = np.sqrt(y[0] * y[0] + y[1] * y[1] + y[2] * y[2])
        for j in range(3):
            y[j] = y[j] / norm
        target_rot[i, 0, 0] = y[1] * z[2] - y[2] * z[1]
        target_rot[i, 1, 0] = y[2] * z[0] - y[0] * z[2]
        target_rot[i, 2, 0] = y[0] * z[1] - y[1] * z[0]
        for j in range(3):
            target_rot[i, j, 1] = y[j]
            target_rot[i, j, 2] = z[j]


@njit(cache=True)
def pid_attitude(
    target_rot, cur, ang, int_rot, rows, k, mixer, torques
):  # pragma: no cover - compiled
    """The attitude loop of :class:`envs.control.TeamPID`: from the target and current
    attitudes (m, 3, 3) and the world angular velocities ``ang`` (m, 3), the attitude
    error ``T^T C - C^T T`` and body rates ``C^T w``, the attitude integrals (in place), the
    clipped torque commands, mixed into (m, 4) ``torques`` (PWM per rotor). ``k``: dt,
    then -P, D, I torque gains and the integral limit (3 each); ``mixer`` (4, 3).
    """
    dt = k[0]
    tq3 = np.empty(3)
    for i in range(rows.shape[0]):
        r = rows[i]
        for j in range(3):
            # e[a, b] = sum_c T[c, a] C[c, b] - C[c, a] T[c, b]: (a, b) = (2,1), (0,2), (1,0)
            a, b = (2, 1) if j == 0 else ((0, 2) if j == 1 else (1, 0))
            re = 0.0
            for c in range(3):
                re += target_rot[i, c, a] * cur[i, c, b]
            for c in range(3):
                re -= cur[i, c, a] * target_rot[i, c, b]
            rate = cur[i, 0, j] * ang[i, 0] + cur[i, 1, j] * ang[i, 1] + cur[i, 2, j] * ang[i, 2]
            ir = int_rot[r, j] - re * dt
            if ir < -k[10 + j]:
                ir = -k[10 + j]
            if ir > k[10 + j]:
                ir = k[10 + j]
            int_rot[r, j] = ir
            tq = k[1 + j] * re + k[4 + j] * -rate + k[7 + j] * ir
            if tq < -3200.0:
                tq = -3200.0
            if tq > 3200.0:
                tq = 3200.0
            tq3[j] = tq
        for q in range(4):
            torques[i, q] = mixer[q, 0] * tq3[0] + mixer[q, 1] * tq3[1] + mixer[q, 2] * tq3[2]


@njit(cache=True)
def pid_rpm(base_pwm, mixed, k, rpm):  # pragma: no cover - compiled
    """Rotor speeds into (m, 4) ``rpm`` from the collective PWM and the mixed torques
    (clipped to the PWM range, then to the rotor limit); ``k``: least and most PWM, the
    PWM-to-rpm scale and constant, the most rpm.
    """
    for i in range(base_pwm.shape[0]):
        for j in range(4):
            pwm = base_pwm[i] + mixed[i, j]
            if pwm < k[0]:
                pwm = k[0]
            if pwm > k[1]:
                pwm = k[1]
            v = k[2] * pwm + k[3]
            if v > k[4]:
                v = k[4]
            rpm[i, j] = v


@njit(cache=True)
def rotor_wrench(rpm, k, rotors, yaw_signs, out):  # pragma: no cover - compiled
    """Clip (m, 4) ``rpm`` to [0, k[0]] in place and write each drone's rotor wrench into
    (m, 4) ``out``: the total thrust ``F = sum kf rpm_i^2`` (N, along body z), the point
    (x, y) in the body plane where a single force F gives the rotors' roll and pitch torque
    (their thrust-weighted centre; the body centre when F = 0), and the yaw torque
    ``km sum(+-rpm_i^2)``. ``k``: most rpm, kf, km; ``rotors`` (4, 2) rotor positions.
    """
    for i in range(rpm.shape[0]):
        f, fx, fy, yaw = 0.0, 0.0, 0.0, 0.0
        for j in range(4):
            v = rpm[i, j]
            if v < 0.0:
                v = 0.0
            if v > k[0]:
                v = k[0]
            rpm[i, j] = v
            fj = v * v * k[1]
            f += fj
            fx += fj * rotors[j, 0]
            fy += fj * rotors[j, 1]
            yaw += yaw_signs[j] * v * v
        out[i, 0] = f
        out[i, 1] = fx / f if f > 0.0 else 0.0
        out[i, 2] = fy / f if f > 0.0 else 0.0
        out[i, 3] = yaw * k[2]


@njit(cache=True)
def quat_rot(quat, rot):  # pragma: no cover - compiled
    """Rotation matrices (m, 3, 3) into ``rot`` from (m, 4) quaternions (x, y, z, w), with
    Bullet's ``btMatrix3x3::setRotation`` arithmetic (``p.getMatrixFromQuaternion``'s).
    """
    for i in range(quat.shape[0]):
        x, y, z, w = quat[i, 0], quat[i, 1], quat[i, 2], quat[i, 3]
        s = 2.0 / (x * x + y * y + z * z + w * w)
        xs, ys, zs = x * s, y * s, z * s
        wx, wy, wz = w * xs, w * ys, w * zs
        xx, xy, xz = x * xs, x * ys, x * zs
        yy, yz, zz = y * ys, y * zs, z * zs
        rot[i, 0, 0], rot[i, 0, 1], rot[i, 0, 2] = 1.0 - (yy + zz), xy - wz, xz + wy
        rot[i, 1, 0], rot[i, 1, 1], rot[i, 1, 2] = xy + wz, 1.0 - (xx + zz), yz - wx
        rot[i, 2, 0], rot[i, 2, 1], rot[i, 2, 2] = xz - wy, yz + wx, 1.0 - (xx + yy)
