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

import numpy as np
import pybullet as p

from envs.engine import ZERO, TeamEngine
from envs.kernels import kinematic_step, point_mass_move
from envs.quadrotor import COLLISION_RADIUS, GRAVITY, MASS

KP = 16.0  # 1/s^2, position gain
KD = 8.0  # 1/s, velocity gain
A_MAX = 1.25 * GRAVITY  # m/s^2, acceleration bound
LEVEL = np.array([0.0, 0.0, 0.0, 1.0])
_EYE = np.eye(3)
_TOUCH2 = (2 * COLLISION_RADIUS) ** 2  # m^2, two centres this close touch
# an acceleration whose squared norm (summed in any order, fused or not) is below this has a
# norm below A_MAX (rounding moves a sum of three squares by < 1e-15 of it): not bounded
_SAFE2 = A_MAX * A_MAX * (1.0 - 1e-6)
_NO_ROWS = np.zeros((0, 3))  # no velocity commands: the references were moved already


class KinematicEngine(TeamEngine):
    """The team as point masses (same interface as :class:`envs.engine.TeamEngine`)."""

    _pairs: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # n -> the i < j index pairs
    _rows_cache: tuple | None = None  # (reference, live agents, what _live_rows returns)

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
        rows, idx, prev, acc, calm = self._live_rows(live)
        if self.config.action_type == "velocity":  # the kernel moves the references
            v = getattr(commands, "team", None)  # envs.spaces.TeamCommands: one float64 array
            if v is None:
                v = np.array([ZERO if (c := commands[a]) is None else c for a in live], np.float64)
        else:
            self._advance_references(commands, rows)
            v = _NO_ROWS
        gust = calm  # the gust term, zero without wind
        if self.config.wind > 0.0:
            forces = self._wind_forces(live, order, rng)
            gust = np.array([forces[a] / MASS if a in forces else ZERO for a in live])
        ref = self.reference
        status = kinematic_step(
            ref.pos, ref.vel, ref.acc, self.pos, self.vel, idx, v, gust, self._k, prev, acc,
            self._clear_lo, self._clear_hi, self._clear_in,
        )
        if status < 0:  # an acceleration may reach A_MAX: bounded by its einsum norm
            norm = np.sqrt(np.einsum("ij,ij->i", acc, acc))  # as before (einsum may fuse)
            closest = point_mass_move(self.pos, self.vel, idx, acc, norm, prev, self._gains)
            status = 2 + (closest <= _TOUCH2 * (1.0 + 1e-9))
        hits: dict[str, str] = {}
        if status & 1:  # maybe touching: the exact test
            self._touching(live, self.pos[rows], hits)
        if status & 2:  # a drone left its clear box: the path and bounds checks
            self._check_paths(live, rows, prev=prev, hits=hits)
        return hits

    def _live_rows(self, live: list[str]) -> tuple:
        """Rows, row numbers, scratch arrays (positions before the step, accelerations) and
        the zero gust of the live agents, kept while they and the reference stay the same.
        """
        got = self._rows_cache
        if got is not None and got[0] is self.reference and got[1] == live:
            return got[2]
        rows = self.rows_of(live)
        idx = self.row_indices(rows)
        m = len(idx)
        out = (rows, idx, np.empty((m, 3)), np.empty((m, 3)), np.zeros((m, 3)))
        self._rows_cache = (self.reference, live, out)
        return out

    def _touching(self, live: list[str], pos: np.ndarray, hits: dict[str, str]) -> None:
        """Record drones whose centres are within two body radii of another's."""
        n = len(live)
        pairs = self._pairs.get(n)
        if pairs is None:
            pairs = self._pairs[n] = np.triu_indices(n, 1)
        d = pos[pairs[0]] - pos[pairs[1]]
        near = np.einsum("ij,ij->i", d, d) <= _TOUCH2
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
        self._gains = np.array([self.config.control_dt, KP, KD, A_MAX])
        ref = self.reference  # the constants of envs.kernels.kinematic_step
        self._k = np.array(
            [ref.dt, ref.accel, ref.leash, *self._gains, _SAFE2, _TOUCH2 * (1.0 + 1e-9)]
        )
        self.quat[:], self.ang_vel[:], self.rot[:] = LEVEL, 0.0, _EYE

    def teleport(self, agent: str, pos: np.ndarray) -> None:
        """Move a live drone to (3,) ``pos`` keeping its velocity; the reference follows."""
        self.reference.reset(self.rows[agent], pos)
        self.pos[self.rows[agent]] = np.asarray(pos, dtype=np.float64)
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
