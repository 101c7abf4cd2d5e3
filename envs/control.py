"""Cascaded PID: position/velocity -> thrust vector -> attitude -> rotor speeds.

Gains, mixer and PWM mapping follow gym-pybullet-drones' ``DSLPIDControl`` for the Crazyflie
2.x in X configuration (public figures); the attitude rate term uses the body angular
velocity instead of finite differences of Euler angles, and the commanded tilt is limited.
``TeamReference`` turns velocity or waypoint commands into a smooth, acceleration-limited
position reference (with acceleration feed-forward), so a zero velocity command holds
position (the integrator removes the steady error). Both work on a whole team at once, one
row per drone (compiled row loops, :mod:`envs.kernels`; each
row's arithmetic is the same as for a lone drone). Measured: hover holds to < 1 mm without
wind and ~3 cm in 0.1 m/s^2 gusts; a 1 m/s velocity step peaks at ~1.5 m/s after 0.5 s and
stays within 10 % after ~1.2 s (the DSL attitude gains are slow for 4 m/s^2 ramps).
"""

from __future__ import annotations

import numpy as np

from envs.kernels import pid_attitude, pid_position, pid_rpm, reference_velocity
from envs.quadrotor import GRAVITY, KF, MASS, MAX_RPM

P_FOR = np.array([0.4, 0.4, 1.25])
I_FOR = np.array([0.05, 0.05, 0.05])
D_FOR = np.array([0.2, 0.2, 0.5])
P_TOR = np.array([70000.0, 70000.0, 60000.0])
I_TOR = np.array([0.0, 0.0, 500.0])
D_TOR = np.array([20000.0, 20000.0, 12000.0])
PWM2RPM_SCALE = 0.2685
PWM2RPM_CONST = 4070.3
MIN_PWM = 20000.0
MAX_PWM = 65535.0
# rows: rotors 0..3; columns: roll, pitch, yaw torque commands (PWM units)
MIXER = np.array([[-0.5, -0.5, -1.0], [-0.5, 0.5, 1.0], [0.5, 0.5, -1.0], [0.5, -0.5, 1.0]])
INT_POS_LIMIT = np.array([2.0, 2.0, 0.15])  # position integral clip per axis
INT_ROT_LIMIT = np.array([1.0, 1.0, 1500.0])  # attitude integral clip per axis
_NEG_P_TOR = -P_TOR
_K_RPM = np.array([MIN_PWM, MAX_PWM, PWM2RPM_SCALE, PWM2RPM_CONST, MAX_RPM])  # pid_rpm's
MAX_TILT = np.radians(35.0)
TAN_TILT = np.tan(MAX_TILT)


class TeamPID:
    """Cascaded position and attitude PID for a team of quadrotors, one row per drone.

    Args:
        n: number of drones (rows).
        control_dt: control period in s (the rotor speeds are held in between).
    """

    def __init__(self, n: int, control_dt: float) -> None:
        self.dt = float(control_dt)
        self.int_pos = np.zeros((n, 3))  # position error integrals
        self.int_rot = np.zeros((n, 3))  # attitude error integrals
        self._k = np.array([  # the constants of envs.kernels.pid_position
            *P_FOR, *I_FOR, *D_FOR, *INT_POS_LIMIT, self.dt, GRAVITY * MASS,
            0.1 * GRAVITY * MASS, TAN_TILT, MASS, 4.0 * KF, PWM2RPM_CONST, PWM2RPM_SCALE,
        ])
        self._k_rot = np.array([self.dt, *_NEG_P_TOR, *D_TOR, *I_TOR, *INT_ROT_LIMIT])

    def compute(
        self,
        rows: np.ndarray | slice,
        ref: TeamReference,
        *,
        pos: np.ndarray,
        vel: np.ndarray,
        rot: np.ndarray,
        ang_vel: np.ndarray,
    ):
        """Rotor speeds (m, 4) float64 in rpm steering drones ``rows`` towards ``ref``'s rows
        (heading 0); ``pos``, ``vel``, ``rot`` (m, 3, 3) and ``ang_vel`` are those drones'
        states, row i for drone ``rows[i]``.
        """
        idx = ref.row_numbers(rows)
        m = len(idx)
        base_pwm, target_rot = np.empty(m), np.empty((m, 3, 3))
        pid_position(
            ref.pos, ref.vel, ref.acc, idx, np.ascontiguousarray(pos), np.ascontiguousarray(vel),
            np.ascontiguousarray(rot), self.int_pos, self._k, base_pwm, target_rot,
        )
        return self._attitude(idx, rot, ang_vel, base_pwm=base_pwm, target_rot=target_rot)

    def _attitude(self, rows, cur, ang, *, base_pwm, target_rot):
        m = len(rows)
        mixed, rpm = np.empty((m, 4)), np.empty((m, 4))
        pid_attitude(
            target_rot, np.ascontiguousarray(cur), np.ascontiguousarray(ang), self.int_rot,
            rows, self._k_rot, MIXER, mixed,
        )
        pid_rpm(base_pwm, mixed, _K_RPM, rpm)
        return rpm


class TeamReference:
    """Position references of a team driven by velocity or waypoint commands, one row each.

    Args:
        positions: (n, 3) initial references in m.
        dt: control period in s.
        leash: a reference never runs further than this (m) ahead of its drone, so a
            blocked drone does not wind up a large error.
        accel: a reference velocity changes by at most this (m/s^2), so a velocity step
            becomes a ramp the drone can follow without overshoot.
    """

    def __init__(self, positions, dt: float, *, leash: float = 0.5, accel: float = 4.0) -> None:
        self.pos = np.array(positions, dtype=np.float64).reshape(-1, 3)
        self.vel = np.zeros_like(self.pos)
        self.acc = np.zeros_like(self.pos)
        self._every = np.arange(len(self.pos))
        self.dt = float(dt)
        self.leash = float(leash)
        self.accel = float(accel)

    def reset(self, row: int, position) -> None:
        """Put row ``row`` at ``position`` (3,), at rest."""
        self.pos[row] = np.asarray(position, dtype=np.float64)
        self.vel[row] = 0.0
        self.acc[row] = 0.0

    def row_numbers(self, rows: np.ndarray | slice) -> np.ndarray:
        """(m,) int64 row numbers of ``rows`` (an index array, or a slice)."""
        return self._every[rows] if isinstance(rows, slice) else rows

    def velocity(self, rows: np.ndarray | slice, v: np.ndarray, drone_pos: np.ndarray) -> None:
        """Advance rows ``rows`` towards velocities ``v`` (m, 3) m/s (acceleration-limited);
        ``drone_pos`` (m, 3) are their drones' positions.
        """
        rows = self.row_numbers(rows)
        reference_velocity(  # dv = v - vel limited to accel dt; vel += dv; pos += vel dt, leashed
            self.pos, self.vel, self.acc, rows, np.ascontiguousarray(v, dtype=np.float64),
            np.ascontiguousarray(drone_pos, dtype=np.float64), self.dt, self.accel, self.leash,
        )

    def waypoint(
        self, rows: np.ndarray, targets: np.ndarray, drone_pos: np.ndarray, *, vmax: float
    ):
        """Move rows ``rows`` towards ``targets`` (m, 3) m at most ``vmax`` m/s, slowing near them
        (a row within 1e-12 m of its target sits on it, at rest).
        """
        targets = np.asarray(targets, dtype=np.float64)
        d = targets - self.pos[rows]
        dist = np.sqrt(_dot(d, d))
        there = dist < 1e-12
        go = ~there
        if go.any():
            g = dist[go]
            speed = np.minimum(np.minimum(vmax, g), g / self.dt)
            self.velocity(rows[go], d[go] / g[:, None] * speed[:, None], drone_pos[go])
        for i, row in zip(np.flatnonzero(there), rows[there]):
            self.pos[row], self.vel[row], self.acc[row] = targets[i], 0.0, 0.0


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products of (m, 3) arrays, summed in index order like ``np.dot``."""
    return np.add.reduce(a * b, axis=1)  # ndarray.sum: three terms summed left to right


def clip_rpm(rpm) -> np.ndarray:
    """(4,) rpm clipped to [0, MAX_RPM]."""
    return np.clip(np.asarray(rpm, dtype=np.float64), 0.0, MAX_RPM)
