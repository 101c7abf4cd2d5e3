"""Observation and action layout of one drone agent (the tables in the env's docstring).

Observation: position (3), linear velocity (3), quaternion (4), angular velocity (3), the
values of the k spec atoms naming the agent (1 true, 0 false, 0.5 neither), the monitor
verdict one-hot (3); float32, clipped into the bounds. Action: by ``action_type``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from envs.quadrotor import MAX_RPM, DroneState
from planner.core.errors import InputError

VERDICTS = ("SATISFIED", "VIOLATED", "INCONCLUSIVE")
VEL_LIMIT = 20.0  # m/s, observation bound
ANG_LIMIT = 100.0  # rad/s, observation bound
POS_MARGIN = 1.0  # m, observation bound beyond the scene bounds
STATE_SIZE = 13  # position, velocity, quaternion, angular velocity


def observation_space(lo: np.ndarray, hi: np.ndarray, n_atoms: int) -> spaces.Box:
    """The observation ``Box`` for (3,) scene bounds ``lo``/``hi`` and ``n_atoms`` atoms."""
    low = np.concatenate(
        [
            lo - POS_MARGIN,
            np.full(3, -VEL_LIMIT),
            -np.ones(4),
            np.full(3, -ANG_LIMIT),
            np.zeros(n_atoms + len(VERDICTS)),
        ]
    )
    high = np.concatenate(
        [
            hi + POS_MARGIN,
            np.full(3, VEL_LIMIT),
            np.ones(4),
            np.full(3, ANG_LIMIT),
            np.ones(n_atoms + len(VERDICTS)),
        ]
    )
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def action_space(action_type: str, vmax: float, *, lo: np.ndarray, hi: np.ndarray) -> spaces.Box:
    """The action ``Box``: velocity (3,) in [-vmax, vmax] m/s, waypoint (3,) inside the (3,)
    bounds ``lo``/``hi`` in m, or rpm (4,) in [0, MAX_RPM].
    """
    if action_type == "velocity":
        return spaces.Box(-vmax, vmax, (3,), dtype=np.float32)
    if action_type == "waypoint":
        return spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
    return spaces.Box(0.0, MAX_RPM, (4,), dtype=np.float32)


def observation(
    state: DroneState, atom_values: Sequence[float], verdict: str, *, space: spaces.Box
) -> np.ndarray:
    """One agent's observation vector (float32, clipped into ``space``)."""
    onehot = [1.0 if verdict == v else 0.0 for v in VERDICTS]
    raw = np.concatenate([state.pos, state.vel, state.quat, state.ang_vel, atom_values, onehot])
    return np.clip(raw.astype(np.float32), space.low, space.high)


def checked_action(agent: str, action: object, space: spaces.Box) -> np.ndarray | None:
    """The action as float64, clipped into ``space``; None when the agent gave none.

    Raises:
        InputError: not numeric, wrong shape or not finite (naming the agent).
    """
    if action is None:
        return None
    try:
        arr = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"action of {agent!r} is not numeric: {action!r}", field="actions") from exc
    if arr.shape != space.shape:
        raise InputError(
            f"action of {agent!r} must have shape {space.shape}, got {arr.shape}", field="actions"
        )
    if not np.all(np.isfinite(arr)):
        raise InputError(f"action of {agent!r} must be finite, got {arr.tolist()}", field="actions")
    return np.clip(arr, space.low.astype(np.float64), space.high.astype(np.float64))
