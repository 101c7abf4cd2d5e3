"""Crazyflie-class quadrotor rigid body in PyBullet: per-rotor thrust and yaw torque.

The body is ``envs/assets/crazyflie.urdf`` (one link, X configuration). Each physics step the
four rotor forces ``rpm_i**2 * KF`` along the body z axis at the rotor positions act on the
body, as their resultant: one ``LINK_FRAME`` force of their sum at their thrust-weighted
centre (the same force and roll/pitch torque; PyBullet adds a force's torque about the
centre of mass, so four calls and one differ only in rounding, ~1e-14 m over 4 s of
tumbling flight), and the yaw torque ``sum(+-rpm_i**2 * KM)`` about body z; PyBullet's default
linear/angular damping is switched off. No drag, ground effect or downwash is modelled.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pybullet as p

from envs.kernels import rotor_wrench

URDF_NAME = "crazyflie.urdf"  # in envs/assets, found when a body is loaded

MASS = 0.027  # kg
ARM = 0.0397  # m, centre to rotor axis
KF = 3.16e-10  # N / rpm^2
KM = 7.94e-12  # N m / rpm^2
IXX = IYY = 1.4e-5  # kg m^2
IZZ = 2.17e-5  # kg m^2
GRAVITY = 9.8  # m/s^2
THRUST2WEIGHT = 2.25
HOVER_RPM = float(np.sqrt(GRAVITY * MASS / (4 * KF)))  # ~14468
MAX_RPM = float(np.sqrt(THRUST2WEIGHT * GRAVITY * MASS / (4 * KF)))  # ~21703
COLLISION_RADIUS = 0.06  # m, the URDF's collision cylinder

_H = ARM / np.sqrt(2.0)
# rotor positions in the body frame: 0 front-right, 1 rear-right, 2 rear-left, 3 front-left
ROTOR_POSITIONS = ((_H, -_H, 0.0), (-_H, -_H, 0.0), (-_H, _H, 0.0), (_H, _H, 0.0))
# yaw torque sign of each rotor (0 and 2 spin one way, 1 and 3 the other)
YAW_SIGNS = np.array([-1.0, 1.0, -1.0, 1.0])
_ROTOR_XY = np.array(ROTOR_POSITIONS)[:, :2].copy()
_K_WRENCH = np.array([MAX_RPM, KF, KM])


def urdf_path() -> Path:
    """The Crazyflie body description shipped in ``envs/assets``."""
    return Path(__file__).resolve().parent / "assets" / URDF_NAME


@dataclass(slots=True)
class DroneState:
    """Kinematic state of one drone, world frame, float64.

    Attributes:
        pos: (3,) position in m.
        quat: (4,) attitude quaternion (x, y, z, w), PyBullet's order.
        vel: (3,) linear velocity in m/s.
        ang_vel: (3,) angular velocity in rad/s (world frame).
        rot: (3, 3) rotation matrix body -> world.
    """

    pos: np.ndarray
    quat: np.ndarray
    vel: np.ndarray
    ang_vel: np.ndarray
    rot: np.ndarray


class Quadrotor:
    """One quadrotor body in a PyBullet client.

    Args:
        client: PyBullet physics client id.
        position: (3,) initial position in m.
        yaw: initial heading in rad.
    """

    def __init__(self, client: int, position, *, yaw: float = 0.0) -> None:
        self.client = client
        self.rpm = np.zeros(4)
        self._calls: list[functools.partial] = []  # one physics step's force calls
        self._vecs: list[list[float]] = []  # thrust, its point, yaw torque (updated in place)
        self.body = p.loadURDF(
            str(urdf_path()),
            [float(v) for v in position],
            p.getQuaternionFromEuler([0.0, 0.0, yaw]),
            flags=p.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=client,
        )
        p.changeDynamics(
            self.body, -1, linearDamping=0.0, angularDamping=0.0, physicsClientId=client
        )
        self.set_rpm(np.zeros(4))

    def remove(self) -> None:
        """Take the body out of the simulation."""
        p.removeBody(self.body, physicsClientId=self.client)

    def reset(self, position, *, yaw: float = 0.0) -> None:
        """Teleport to ``position`` at rest, level, heading ``yaw``; rotors stopped."""
        p.resetBasePositionAndOrientation(
            self.body,
            [float(v) for v in position],
            p.getQuaternionFromEuler([0.0, 0.0, yaw]),
            physicsClientId=self.client,
        )
        p.resetBaseVelocity(
            self.body, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], physicsClientId=self.client
        )
        self.set_rpm(np.zeros(4))

    def teleport(self, position) -> None:
        """Move to ``position`` keeping attitude and velocity (fault injection)."""
        _, quat = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        p.resetBasePositionAndOrientation(
            self.body, [float(v) for v in position], quat, physicsClientId=self.client
        )

    def state(self) -> DroneState:
        pos, quat = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        vel, ang = p.getBaseVelocity(self.body, physicsClientId=self.client)
        rot = np.array(p.getMatrixFromQuaternion(quat), dtype=np.float64).reshape(3, 3)
        return DroneState(
            pos=np.array(pos, dtype=np.float64),
            quat=np.array(quat, dtype=np.float64),
            vel=np.array(vel, dtype=np.float64),
            ang_vel=np.array(ang, dtype=np.float64),
            rot=rot,
        )

    def set_rpm(self, rpm) -> None:
        """Hold these rotor speeds (4,) in rpm, clipped to [0, MAX_RPM], until changed."""
        set_team_rpm([self], np.asarray(rpm, dtype=np.float64)[None, :])

    def force_calls(self) -> list[functools.partial]:
        """The PyBullet calls of one physics step's rotor wrench, in order (the thrust
        resultant by ``applyExternalForce``, then the yaw torque by ``applyExternalTorque``),
        made once per ``set_rpm``. Call them before every ``stepSimulation`` (PyBullet clears
        external forces each step).
        """
        return self._calls

    def apply_gust(self, force) -> None:
        """Apply a world-frame force (3,) in N at the centre of mass, for one physics step."""
        pos, _ = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        p.applyExternalForce(
            self.body, -1, [float(v) for v in force], pos, p.WORLD_FRAME,
            physicsClientId=self.client,
        )


def set_team_rpm(drones: list[Quadrotor], rpm: np.ndarray) -> None:
    """Hold rotor speeds ``rpm[i]`` (m, 4) rpm, clipped to [0, MAX_RPM], on ``drones[i]``:
    the thrust resultant and yaw torque of the whole team in one compiled loop
    (:func:`envs.kernels.rotor_wrench`).
    """
    rpm = np.array(rpm, dtype=np.float64, order="C")
    wrench = np.empty((len(rpm), 4))
    rotor_wrench(rpm, _K_WRENCH, _ROTOR_XY, YAW_SIGNS, wrench)
    for drone, r, (f, x, y, yaw) in zip(drones, rpm, wrench.tolist()):
        drone.rpm = r
        vecs = drone._vecs
        if vecs:  # the calls are made: their vectors take the new values
            vecs[0][2], vecs[1][0], vecs[1][1], vecs[2][2] = f, x, y, yaw
            continue
        body, client = drone.body, drone.client
        vecs = drone._vecs = [[0.0, 0.0, f], [x, y, 0.0], [0.0, 0.0, yaw]]
        drone._calls = [
            functools.partial(
                p.applyExternalForce, body, -1, vecs[0], vecs[1], p.LINK_FRAME,
                physicsClientId=client,
            ),
            functools.partial(
                p.applyExternalTorque, body, -1, vecs[2], p.LINK_FRAME, physicsClientId=client
            ),
        ]
