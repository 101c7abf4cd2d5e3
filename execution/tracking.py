"""Tracking controller: reference trajectory + measured positions -> the environment's actions.

``velocity`` actions (the default) are feed-forward plus proportional feedback,
``v = v_ref(t) + kp * (p_ref(t) - p)``, clipped to the action space; the environment's own
cascaded PID turns them into rotor speeds. ``waypoint`` actions are the reference position
itself. In a 2D scene the drones fly at a fixed altitude: action components beyond the scene's
dimensions hold it (zero vertical velocity, or the drone's current altitude as the waypoint).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from gymnasium.spaces import Box

from execution.trajectory import Trajectory

ACTION_TYPES = ("velocity", "waypoint")


class Tracker:
    """Per-tick actions that make every robot follow its reference.

    Args:
        trajectory: the team's reference trajectory.
        action_type: ``velocity`` or ``waypoint`` (as the environment was created).
        spaces: agent -> the environment's action space (a gymnasium ``Box``); actions are
            clipped into it and sized like it.
        kp: position gain in 1/s of the velocity law.
    """

    def __init__(
        self,
        trajectory: Trajectory,
        *,
        action_type: str = "velocity",
        spaces: Mapping[str, Box],
        kp: float = 0.3,
    ) -> None:
        if action_type not in ACTION_TYPES:
            raise ValueError(f"action_type must be one of {ACTION_TYPES}, got {action_type!r}")
        if kp < 0:
            raise ValueError(f"kp must be >= 0, got {kp}")
        self.trajectory = trajectory
        self.action_type = action_type
        self.kp = float(kp)
        self._low = {a: np.asarray(s.low, dtype=np.float64) for a, s in spaces.items()}
        self._high = {a: np.asarray(s.high, dtype=np.float64) for a, s in spaces.items()}
        self._dtype = {a: s.dtype for a, s in spaces.items()}

    def action(self, agent: str, t: float, position, *, dt: float = 0.0) -> np.ndarray:
        """The action for ``agent`` at time ``t`` (s) given its measured position (m).

        Args:
            agent: the robot.
            t: time of the current control tick in s.
            position: (d,) measured position in m.
            dt: control period in s; when > 0 the feed-forward velocity is the reference's
                displacement over the coming period divided by ``dt`` (exact for the
                environment's integrating velocity reference), else the reference velocity.

        Returns:
            (n,) array of the action space's dtype and size, inside its bounds.
        """
        ref = self.trajectory.reference(agent, t)
        d = self.trajectory.dims
        pos = np.asarray(position, dtype=np.float64)
        low, high = self._low[agent], self._high[agent]
        n = low.shape[0]
        if self.action_type == "velocity":
            if dt > 0:
                ahead = self.trajectory.reference(agent, t + dt).position
                ff = (ahead - ref.position) / dt
            else:
                ff = ref.velocity
            out = np.zeros(n)
            out[:d] = ff + self.kp * (ref.position - pos[:d])
        else:
            out = pos[:n].copy() if pos.shape[0] >= n else np.zeros(n)
            out[:d] = ref.position
        return np.clip(out, low, high).astype(self._dtype[agent])

    def actions(
        self, t: float, positions: Mapping[str, object], *, dt: float = 0.0
    ) -> dict[str, np.ndarray]:
        """Actions for every agent in ``positions`` (agent -> measured position)."""
        return {a: self.action(a, t, p, dt=dt) for a, p in positions.items()}
