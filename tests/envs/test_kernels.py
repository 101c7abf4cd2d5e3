"""The compiled row loops (envs.kernels) equal the numpy forms they replaced: bit for bit,
or (the attitude loop and the rotor wrench, whose sums are grouped differently) to rounding."""

from __future__ import annotations

import numpy as np
import pytest

from envs.kernels import (
    clip_finite,
    gather_clip,
    in_boxes,
    kinematic_step,
    pid_attitude,
    point_mass_acc,
    point_mass_move,
    quat_rot,
    reference_velocity,
    rotor_wrench,
    team_gather_clip,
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


@pytest.mark.parametrize("seed", range(4))
def test_fused_kinematic_step_equals_the_separate_kernels(seed):
    """kinematic_step against the calls it fuses (the reference update, the accelerations,
    the einsum norms, the move, the clear-box test), on a subset of rows in any order, with
    and without velocity commands, accelerations on both sides of A_MAX, clear boxes that
    hold the new positions or not (NaN: none), 2D and 3D boxes."""
    rng = np.random.default_rng(10 + seed)
    dt, amax, touch = 1 / 48, 12.25, 0.0144 * (1 + 1e-9)
    k = np.array([dt, 4.0, 0.5, dt, 16.0, 8.0, amax, amax * amax * (1 - 1e-6), touch])
    gains = k[3:7]
    seen = set()
    for _ in range(300):
        n, sc = int(rng.integers(1, 9)), 10.0 ** rng.uniform(-2, 0.7)
        rows = rng.permutation(n)[: int(rng.integers(1, n + 1))]
        m, d = len(rows), int(rng.integers(2, 4))
        ref = [rng.normal(0, sc, (n, 3)) for _ in range(3)]
        pos, vel = rng.normal(0, sc, (n, 3)), rng.normal(0, sc, (n, 3))
        v = rng.normal(0, sc, (m, 3)) if rng.random() < 0.7 else np.zeros((0, 3))
        gust = rng.normal(0, sc, (m, 3))
        half = rng.uniform(0, 0.3, (n, 1))
        lo, hi = pos[:, :d] - half, pos[:, :d] + half
        lo[rng.random(n) < 0.2] = np.nan
        flag = rng.random(n) < 0.8
        # the separate calls (the engine's steps before the fused kernel)
        r_g, p_g, v_g = [a.copy() for a in ref], pos.copy(), vel.copy()
        prev_g = p_g[rows].copy()
        if len(v):
            reference_velocity(*r_g, rows, v, prev_g, dt, 4.0, 0.5)
        acc_g = np.empty((m, 3))
        point_mass_acc(*r_g, p_g, v_g, rows, gust, gains, acc_g)
        norm = np.sqrt(np.einsum("ij,ij->i", acc_g, acc_g))
        closest = point_mass_move(p_g, v_g, rows, acc_g, norm, prev_g, gains)
        inside = np.empty(m, bool)
        every = in_boxes(p_g[rows][:, :d], lo[rows], hi[rows], flag[rows], inside)
        # fused, with the engine's fallback when it returns -1
        r_f, p_f, v_f = [a.copy() for a in ref], pos.copy(), vel.copy()
        prev_f, acc_f = np.empty((m, 3)), np.empty((m, 3))
        status = kinematic_step(*r_f, p_f, v_f, rows, v, gust, k, prev_f, acc_f, lo, hi, flag)
        seen.add(status)
        if status < 0:
            assert norm.max() >= amax * (1 - 1e-6) ** 0.5 * (1 - 1e-12)
            assert np.array_equal(p_f, pos) and np.array_equal(v_f, vel)  # nothing moved
            nf = np.sqrt(np.einsum("ij,ij->i", acc_f, acc_f))
            point_mass_move(p_f, v_f, rows, acc_f, nf, prev_f, gains)
        else:
            assert norm.max() <= amax
            assert status == (closest <= touch) + 2 * (not every)
        for want, got in zip((*r_g, p_g, v_g, prev_g, acc_g), (*r_f, p_f, v_f, prev_f, acc_f)):
            assert _same(want, got)
    assert seen == {-1, 0, 1, 2, 3}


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
    team = [rng.normal(0, 1e3, (5, k)) for k in (3, 3, 4, 3)]  # the observer's one kernel
    team[1] = team[1][::-1]  # not contiguous
    source = np.concatenate([*team, source[:3]], axis=None)
    idx = rng.integers(0, len(source), (4, 20))
    gather_clip(source, idx, lo, hi, want := np.empty((4, 20), np.float32))
    team_gather_clip(*team, source[-3:].copy(), idx, lo, hi, out)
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


def _rotations(rng, n):
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return q


def test_quaternion_matrices_equal_pybullets():
    import pybullet as p

    q = _rotations(np.random.default_rng(2), 200)
    q[0] = (0.0, 0.0, 0.0, 1.0)
    rot = np.empty((len(q), 3, 3))
    quat_rot(q, rot)
    want = np.array([p.getMatrixFromQuaternion(x.tolist()) for x in q]).reshape(-1, 3, 3)
    assert np.array_equal(rot, want)


def test_attitude_loop_equals_its_matrix_form():
    """The attitude error T^T C - C^T T and body rates C^T w as numpy matrix products, the
    integral and clip of each axis, the mixer product: the same to rounding."""
    from envs.control import MIXER, P_TOR, TeamPID

    rng = np.random.default_rng(5)
    pid = TeamPID(6, 1 / 48)
    for _ in range(20):
        t_rot, c_rot = np.empty((6, 3, 3)), np.empty((6, 3, 3))
        quat_rot(_rotations(rng, 6), t_rot)
        quat_rot(_rotations(rng, 6), c_rot)
        ang = rng.normal(0, 3, (6, 3))
        rows = rng.permutation(6)[:4]
        t_rot, c_rot, ang = t_rot[:4], c_rot[:4], ang[:4]
        e = np.swapaxes(t_rot, 1, 2) @ c_rot - np.swapaxes(c_rot, 1, 2) @ t_rot
        err = np.stack([e[:, 2, 1], e[:, 0, 2], e[:, 1, 0]], axis=1)
        rate = (np.swapaxes(c_rot, 1, 2) @ ang[:, :, None])[:, :, 0]
        k = pid._k_rot
        integ = np.clip(pid.int_rot[rows] - err * k[0], -k[10:13], k[10:13])
        tq = np.clip(-P_TOR * err - k[4:7] * rate + k[7:10] * integ, -3200.0, 3200.0)
        want = tq @ MIXER.T
        got = np.empty((4, 4))
        pid_attitude(t_rot, c_rot, ang, pid.int_rot, rows, k, MIXER, got)
        assert np.allclose(pid.int_rot[rows], integ, rtol=1e-12, atol=1e-12)
        assert np.allclose(got, want, rtol=1e-12, atol=1e-8)


def test_rotor_wrench_is_the_resultant_of_the_four_rotor_forces():
    from envs.quadrotor import KF, KM, MAX_RPM, ROTOR_POSITIONS, YAW_SIGNS

    rng = np.random.default_rng(4)
    rpm = rng.uniform(-2000, 1.2 * MAX_RPM, (50, 4))
    rpm[3] = 0.0  # no thrust: the force acts at the centre
    clipped = np.clip(rpm, 0.0, MAX_RPM)
    out = np.empty((50, 4))
    rotors = np.array(ROTOR_POSITIONS)
    rotor_wrench(rpm, np.array([MAX_RPM, KF, KM]), rotors[:, :2].copy(), YAW_SIGNS, out)
    assert np.array_equal(rpm, clipped)
    forces = np.zeros((50, 4, 3))
    forces[:, :, 2] = clipped**2 * KF
    torque = np.cross(rotors[None], forces).sum(axis=1)  # about the centre of mass
    at = np.stack([out[:, 1], out[:, 2], np.zeros(50)], axis=1)
    resultant = np.zeros((50, 3))
    resultant[:, 2] = out[:, 0]
    assert np.allclose(out[:, 0], forces[:, :, 2].sum(axis=1), rtol=1e-15)
    assert np.allclose(np.cross(at, resultant), torque, rtol=1e-12, atol=1e-22)
    assert np.allclose(out[:, 3], clipped**2 @ YAW_SIGNS * KM, rtol=1e-12, atol=1e-20)
    assert np.array_equal(out[3], np.zeros(4))
