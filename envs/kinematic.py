"""A point-mass team for fast rollouts (``dynamics="kinematic"``): no physics engine step.

Each drone is a point with position p and velocity v that tracks the same reference as the
PyBullet team (:class:`envs.control.TeamReference`, driven by the same velocity or waypoint
actions) with a bounded-acceleration response, integrated once per control step h
(semi-implicit Euler; ``physics_hz`` is not used)::

    a = clip(a_ref + KP (p_ref - p) + KD (v_ref - v) + gust, |a| <= A_MAX)
    v += h a;  p += h v

(``KP = 16 /s^2``, ``KD = 8 /s``: critically damped at 4 rad/s, a time constant of 0.25 s;
``A_MAX = 1.25 g``, the Crazyflie's thrust margin.) The attitude stays level (quaternion
(0, 0, 0, 1), zero angular velocity). Collisions use the PyBullet form's path and bounds
checks (:meth:`envs.engine.TeamEngine._check_paths`: a drone collides when its path crosses
an obstacle or leaves the bounds); two drones collide when their centres come within twice
the body radius (``COLLISION_RADIUS``) at a control tick (at most 2 vmax / control_hz
apart between ticks, 8 cm at the defaults: no drone passes through another unseen). The PyBullet bodies stay only for
rendering (moved to the states before a frame).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from math import sqrt

import numpy as np
import pybullet as p

from envs.engine import ZERO, TeamEngine
from envs.quadrotor import COLLISION_RADIUS, GRAVITY, MASS

KP = 16.0  # 1/s^2, position gain
KD = 8.0  # 1/s, velocity gain
A_MAX = 1.25 * GRAVITY  # m/s^2, acceleration bound
LEVEL = np.array([0.0, 0.0, 0.0, 1.0])
_EYE = np.eye(3)
_SQRT3 = sqrt(3.0) * (1.0 + 1e-12)
_MARGIN = 1e-9  # m, covers the rounding of the positions and distances


class KinematicEngine(TeamEngine):
    """The team as point masses (same interface as :class:`envs.engine.TeamEngine`)."""

    _pairs: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # n -> the i < j index pairs
    _gap = -np.inf  # m, a lower bound on the live drones' pair distances (-inf: none known)

    def step(
        self,
        commands: Mapping[str, np.ndarray | None],
        order: Sequence[str],
        rng: np.random.Generator,
    ) -> dict[str, str]:
        """Advance the references, integrate one point-mass step, check collisions.

        Args:
            commands: live agent -> checked action (None: hold).
            order: every agent in the fixed order of the gust draws.
            rng: the environment's generator (gusts).

        Returns:
            live agent -> what it collided with (``obstacle <i>``, ``drone <name>``, ``bounds``).
        """
        live = list(commands)
        rows = self.rows_of(live)
        self._advance_references(commands, rows)
        forces = self._wind_forces(live, order, rng)
        ref = self.reference
        prev = self.pos[rows].copy()
        vel = self.vel[rows]
        h = self.config.control_dt
        # acc = ref.acc + KP (p_ref - p) + KD (v_ref - v), in place (sums commute exactly)
        acc = ref.pos[rows] - prev
        acc *= KP
        acc += ref.acc[rows]
        damp = ref.vel[rows] - vel
        damp *= KD
        acc += damp
        if forces:
            acc += np.array([forces[a] / MASS if a in forces else ZERO for a in live])
        else:
            acc += 0.0  # the gust term, zero without wind
        norm = np.sqrt(np.einsum("ij,ij->i", acc, acc))
        if max(norm.tolist()) > A_MAX:
            big = norm > A_MAX
            acc[big] *= (A_MAX / norm[big])[:, None]
        acc *= h
        vel = vel + acc
        pos = h * vel
        pos += prev
        hits: dict[str, str] = {}
        self._touching(live, pos, vel=vel, hits=hits)
        self.pos[rows], self.vel[rows] = pos, vel  # attitude: level since reset
        self._check_paths(live, rows, prev=prev, hits=hits)
        return hits

    def _touching(
        self, live: list[str], pos: np.ndarray, *, vel: np.ndarray, hits: dict[str, str]
    ) -> None:
        """Record drones whose centres are within two body radii of another's (``pos``,
        ``vel``: the live drones' new states). The pairs are tested only when the distance
        bound ``_gap`` (the closest pair at the last test, less twice the largest step since)
        does not prove them all apart.
        """
        n = len(live)
        if n < 2:
            return
        touch = 2 * COLLISION_RADIUS
        # no drone moved further than h |v|_inf sqrt(3) (plus rounding: the margin)
        move = self.config.control_dt * max(map(abs, vel.ravel().tolist())) * _SQRT3
        self._gap -= 2.0 * move + _MARGIN
        if self._gap > touch + _MARGIN:
            return
        pairs = self._pairs.get(n)
        if pairs is None:
            pairs = self._pairs[n] = np.triu_indices(n, 1)
        d = pos[pairs[0]] - pos[pairs[1]]
        dist2 = np.einsum("ij,ij->i", d, d)
        self._gap = sqrt(min(dist2.tolist())) - _MARGIN
        near = dist2 <= touch**2
        if not near.any():
            return
        close = near.nonzero()[0]
        partner: dict[int, int] = {}  # each drone's first close partner in live order
        for k in close.tolist():
            i, j = int(pairs[0][k]), int(pairs[1][k])
            partner[i] = min(partner.get(i, j), j)
            partner[j] = min(partner.get(j, i), i)
        for i in sorted(partner):
            hits.setdefault(live[i], f"drone {live[partner[i]]}")

    def reset(self, starts: Mapping[str, np.ndarray]) -> None:
        """The team at rest at its starts, level (quaternion (0, 0, 0, 1), no rotation)."""
        super().reset(starts)
        self._gap = -np.inf
        self.quat[:], self.ang_vel[:], self.rot[:] = LEVEL, 0.0, _EYE

    def teleport(self, agent: str, pos: np.ndarray) -> None:
        """Move a live drone to (3,) ``pos`` keeping its velocity; the reference follows."""
        self.reference.reset(self.rows[agent], pos)
        self.pos[self.rows[agent]] = np.asarray(pos, dtype=np.float64)
        self._gap = -np.inf
        self.forget_clear(self.rows[agent])

    def image(self, target: np.ndarray, dist: float) -> np.ndarray:
        """An RGB frame with the bodies moved to the point-mass states first."""
        for agent, drone in self.drones.items():
            p.resetBasePositionAndOrientation(
                drone.body,
                self.pos[self.rows[agent]].tolist(),
                LEVEL.tolist(),
                physicsClientId=self._client(),
            )
        return super().image(target, dist)
