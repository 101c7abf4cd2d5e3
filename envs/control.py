"""Cascaded PID: position/velocity -> thrust vector -> attitude -> rotor speeds.

Gains, mixer and PWM mapping follow gym-pybullet-drones' ``DSLPIDControl`` for the Crazyflie
2.x in X configuration (public figures); the attitude rate term uses the body angular
velocity instead of finite differences of Euler angles, and the commanded tilt is limited.
``Reference`` turns velocity or waypoint commands into a smooth, acceleration-limited
position reference (with acceleration feed-forward), so a zero velocity command holds
position (the integrator removes the steady error). Measured: hover holds to < 1 mm without
wind and ~3 cm in 0.1 m/s^2 gusts; a 1 m/s velocity step peaks at ~1.5 m/s after 0.5 s and
stays within 10 % after ~1.2 s (the DSL attitude gains are slow for 4 m/s^2 ramps).
"""

from __future__ import annotations

import numpy as np

from envs.quadrotor import GRAVITY, KF, MASS, MAX_RPM, DroneState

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
MAX_TILT = np.radians(35.0)
TAN_TILT = np.tan(MAX_TILT)


class PIDController:
    """Cascaded position and attitude PID for one quadrotor.

    Args:
        control_dt: control period in s (the rotor speeds are held in between).
    """

    def __init__(self, control_dt: float) -> None:
        self.dt = float(control_dt)
        self.int_pos = np.zeros(3)  # position error integral
        self.int_rot = np.zeros(3)  # attitude error integral

    def reset(self) -> None:
        """Clear the integrators."""
        self.int_pos = np.zeros(3)
        self.int_rot = np.zeros(3)

    def compute(
        self, state: DroneState, target_pos, target_vel, *, target_acc=None, target_yaw: float = 0.0
    ):
        """Rotor speeds (4,) float64 in rpm that steer towards the target.

        Args:
            state: current drone state.
            target_pos: (3,) reference position in m.
            target_vel: (3,) reference velocity in m/s.
            target_acc: (3,) reference acceleration in m/s^2 (feed-forward), or None.
            target_yaw: heading in rad.
        """
        pos_e = np.asarray(target_pos, dtype=np.float64) - state.pos
        vel_e = np.asarray(target_vel, dtype=np.float64) - state.vel
        self.int_pos = self.int_pos + pos_e * self.dt
        self.int_pos = np.minimum(np.maximum(self.int_pos, -2.0), 2.0)
        self.int_pos[2] = min(max(float(self.int_pos[2]), -0.15), 0.15)
        thrust = P_FOR * pos_e + I_FOR * self.int_pos + D_FOR * vel_e
        thrust[2] += GRAVITY * MASS
        if target_acc is not None:
            thrust += MASS * np.asarray(target_acc, dtype=np.float64)
        # limit the tilt of the thrust vector (keeps large commands flyable)
        thrust[2] = max(thrust[2], 0.1 * GRAVITY * MASS)
        horiz = np.hypot(thrust[0], thrust[1])
        max_h = TAN_TILT * thrust[2]
        if horiz > max_h:
            thrust[:2] *= max_h / horiz
        scalar = max(0.0, float(np.dot(thrust, state.rot[:, 2])))
        base_pwm = (np.sqrt(scalar / (4.0 * KF)) - PWM2RPM_CONST) / PWM2RPM_SCALE
        z_ax = thrust / np.sqrt(thrust @ thrust)
        x_c = np.array([np.cos(target_yaw), np.sin(target_yaw), 0.0])
        y_ax = _cross(z_ax, x_c)
        y_ax /= np.sqrt(y_ax @ y_ax)
        x_ax = _cross(y_ax, z_ax)
        target_rot = np.column_stack([x_ax, y_ax, z_ax])
        return self._attitude(state, base_pwm, target_rot)

    def _attitude(self, state: DroneState, base_pwm: float, target_rot: np.ndarray):
        cur = state.rot
        e = target_rot.T @ cur - cur.T @ target_rot
        rot_e = np.array([e[2, 1], e[0, 2], e[1, 0]])
        rate_e = -(cur.T @ state.ang_vel)  # target body rates are zero
        self.int_rot = self.int_rot - rot_e * self.dt
        self.int_rot = np.minimum(np.maximum(self.int_rot, -1500.0), 1500.0)
        self.int_rot[:2] = np.minimum(np.maximum(self.int_rot[:2], -1.0), 1.0)
        torques = -P_TOR * rot_e + D_TOR * rate_e + I_TOR * self.int_rot
        torques = np.minimum(np.maximum(torques, -3200.0), 3200.0)
        pwm = np.minimum(np.maximum(base_pwm + MIXER @ torques, MIN_PWM), MAX_PWM)
        return np.minimum(PWM2RPM_SCALE * pwm + PWM2RPM_CONST, MAX_RPM)


class Reference:
    """Position reference driven by velocity or waypoint commands.

    Args:
        position: (3,) initial reference in m.
        dt: control period in s.
        leash: the reference never runs further than this (m) ahead of the drone, so a
            blocked drone does not wind up a large error.
        accel: the reference velocity changes by at most this (m/s^2), so a velocity step
            becomes a ramp the drone can follow without overshoot.
    """

    def __init__(self, position, dt: float, *, leash: float = 0.5, accel: float = 4.0) -> None:
        self.pos = np.asarray(position, dtype=np.float64).copy()
        self.vel = np.zeros(3)
        self.acc = np.zeros(3)
        self.dt = float(dt)
        self.leash = float(leash)
        self.accel = float(accel)

    def reset(self, position) -> None:
        self.pos = np.asarray(position, dtype=np.float64).copy()
        self.vel = np.zeros(3)
        self.acc = np.zeros(3)

    def velocity(self, v, drone_pos) -> None:
        """Advance the reference towards velocity ``v`` (3,) m/s (acceleration-limited)."""
        dv = np.asarray(v, dtype=np.float64) - self.vel
        step = float(np.sqrt(dv @ dv))
        limit = self.accel * self.dt
        dv = dv if step <= limit else dv * (limit / step)
        self.acc = dv / self.dt
        self.vel = self.vel + dv
        self.pos = self.pos + self.vel * self.dt
        off = self.pos - drone_pos
        dist = float(np.linalg.norm(off))
        if dist > self.leash:
            self.pos = drone_pos + off * (self.leash / dist)

    def waypoint(self, target, drone_pos, *, vmax: float, gain: float = 1.0) -> None:
        """Move the reference towards ``target`` (3,) m at most ``vmax`` m/s, slowing near it."""
        d = np.asarray(target, dtype=np.float64) - self.pos
        dist = float(np.linalg.norm(d))
        if dist < 1e-12:
            self.vel = np.zeros(3)
            self.acc = np.zeros(3)
            self.pos = np.asarray(target, dtype=np.float64).copy()
            return
        speed = min(vmax, gain * dist, dist / self.dt)
        self.velocity(d / dist * speed, drone_pos)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product of two (3,) vectors (np.cross is slow on single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def clip_rpm(rpm) -> np.ndarray:
    """(4,) rpm clipped to [0, MAX_RPM]."""
    return np.clip(np.asarray(rpm, dtype=np.float64), 0.0, MAX_RPM)
