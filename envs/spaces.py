"""Observation and action layout of one drone agent (the tables in the env's docstring).

Observation: position (3), linear velocity (3), quaternion (4), angular velocity (3), the
values of the k spec atoms naming the agent (1 true, 0 false, 0.5 neither), the monitor
verdict one-hot (3), then the optional parts: the automaton state one-hot (n) and whether the
trace so far satisfies the formula (1), each target region's centre minus the drone's
position (3 per region); float32, clipped into the bounds. Action: by ``action_type``, in
physical units or normalised to [-1, 1] (:func:`to_command`).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence

import numpy as np
from gymnasium import spaces

from envs.kernels import clip_finite
from envs.quadrotor import HOVER_RPM, MAX_RPM, DroneState
from planner.core.errors import InputError
from planner.ltl import Monitor, Verdict
from planner.ltl.automaton import Automaton
from planner.ltl.progress import reachable_states

VERDICTS = ("SATISFIED", "VIOLATED", "INCONCLUSIVE")
VERDICT_TEXT = {v: v.value for v in Verdict}  # a verdict's str, without the enum's property
VEL_LIMIT = 20.0  # m/s, observation bound
ANG_LIMIT = 100.0  # rad/s, observation bound
POS_MARGIN = 1.0  # m, observation bound beyond the scene bounds
STATE_SIZE = 13  # position, velocity, quaternion, angular velocity
_NONE = type(None)
RPM_SPAN = 0.05  # normalised rpm: HOVER_RPM * (1 + RPM_SPAN * a), as gym-pybullet-drones


def observation_space(
    lo: np.ndarray, hi: np.ndarray, n_atoms: int, *, n_states: int = 0, n_regions: int = 0
) -> spaces.Box:
    """The observation ``Box`` for (3,) scene bounds ``lo``/``hi``, ``n_atoms`` atoms, an
    ``n_states`` automaton one-hot plus its accepting flag (none when 0) and ``n_regions``
    region offsets.
    """
    reach = hi - lo + 2 * POS_MARGIN
    flags = n_states + 1 if n_states else 0
    low = np.concatenate(
        [
            lo - POS_MARGIN,
            np.full(3, -VEL_LIMIT),
            -np.ones(4),
            np.full(3, -ANG_LIMIT),
            np.zeros(n_atoms + len(VERDICTS) + flags),
            np.tile(-reach, n_regions),
        ]
    )
    high = np.concatenate(
        [
            hi + POS_MARGIN,
            np.full(3, VEL_LIMIT),
            np.ones(4),
            np.full(3, ANG_LIMIT),
            np.ones(n_atoms + len(VERDICTS) + flags),
            np.tile(reach, n_regions),
        ]
    )
    return spaces.Box(low.astype(np.float32), high.astype(np.float32), dtype=np.float32)


def action_space(
    action_type: str, vmax: float, *, lo: np.ndarray, hi: np.ndarray, normalized: bool = False
) -> spaces.Box:
    """The action ``Box``: velocity (3,) in [-vmax, vmax] m/s, waypoint (3,) inside the (3,)
    bounds ``lo``/``hi`` in m, or rpm (4,) in [0, MAX_RPM]; [-1, 1] of the same shape when
    ``normalized``.
    """
    if normalized:
        return spaces.Box(-1.0, 1.0, (4 if action_type == "rpm" else 3,), dtype=np.float32)
    if action_type == "velocity":
        return spaces.Box(-vmax, vmax, (3,), dtype=np.float32)
    if action_type == "waypoint":
        return spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
    return spaces.Box(0.0, MAX_RPM, (4,), dtype=np.float32)


def to_command(
    action_type: str, action: np.ndarray, *, vmax: float, lo: np.ndarray, hi: np.ndarray
) -> np.ndarray:
    """A normalised action in [-1, 1] in physical units: velocity ``vmax * a`` m/s per axis,
    waypoint ``lo + (a + 1) / 2 * (hi - lo)`` m, rpm ``HOVER_RPM * (1 + 0.05 * a)``.
    """
    if action_type == "velocity":
        return vmax * action
    if action_type == "waypoint":
        return lo + (action + 1.0) / 2.0 * (hi - lo)
    return HOVER_RPM * (1.0 + RPM_SPAN * action)


def observation(
    state: DroneState,
    atom_values: Sequence[float],
    verdict: str,
    *,
    space: spaces.Box,
    extra: Sequence[float] = (),
) -> np.ndarray:
    """One agent's observation vector (float32, clipped into ``space``); ``extra`` holds the
    optional parts (automaton one-hot and flag, region offsets) in that order.
    """
    onehot = [1.0 if verdict == v else 0.0 for v in VERDICTS]
    raw = np.concatenate(
        [state.pos, state.vel, state.quat, state.ang_vel, atom_values, onehot, extra]
    )
    return np.minimum(np.maximum(raw.astype(np.float32), space.low), space.high)


class TeamCommands(Mapping[str, np.ndarray | None]):
    """agent -> checked action (None: hold), as :func:`checked_actions` returns it, in the
    agents' order; ``team`` is the (m, ...) float64 array of the actions in that order when
    every agent gave one (its rows are the values, made on first look-up), else None.
    """

    __slots__ = ("_agents", "_values", "team")

    def __init__(
        self, agents: Sequence[str], values: dict | None = None, team: np.ndarray | None = None
    ) -> None:
        self._agents, self._values, self.team = agents, values, team

    def __getitem__(self, agent: str) -> np.ndarray | None:
        if self._values is None:
            self._values = dict(zip(self._agents, self.team))  # type: ignore[arg-type]
        return self._values[agent]

    def __iter__(self) -> Iterator[str]:
        return iter(self._agents)

    def __len__(self) -> int:
        return len(self._agents)


def checked_actions(
    agents: Sequence[str], actions: Mapping[str, object], space: spaces.Box
) -> TeamCommands:
    """:func:`checked_action` of each agent's action (None when it gave none), checked for
    the whole team in one conversion when every agent gave a well-formed one.
    """
    given = [actions.get(a) for a in agents]
    if _NONE not in map(type, given):  # every agent gave one
        try:
            arr = np.asarray(given, dtype=np.float64)
        except (TypeError, ValueError):
            arr = None
        shape = space.shape
        if (
            arr is not None
            and len(shape) == 1
            and arr.shape == (len(agents), *shape)
            and clip_finite(arr, space.low, space.high)
        ):
            return TeamCommands(list(agents), team=arr)
    values = {a: checked_action(a, g, space) for a, g in zip(agents, given)}
    return TeamCommands(list(values), values)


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
        raise InputError(
            f"action of {agent!r} is not numeric: {action!r}", field="actions"
        ) from exc
    if arr.shape != space.shape:
        raise InputError(
            f"action of {agent!r} must have shape {space.shape}, got {arr.shape}", field="actions"
        )
    if not np.isfinite(arr).all():
        raise InputError(f"action of {agent!r} must be finite, got {arr.tolist()}", field="actions")
    return np.minimum(
        np.maximum(arr, space.low), space.high
    )  # float64: float32 bounds widen exactly


def one_hot_states(automaton: Automaton, *, file: str) -> tuple[int, ...]:
    """The automaton states the one-hot observation lists (``observe_automaton``), in order.

    Raises:
        InputError: the formula's automaton has over 64 reachable states (``file``: the scene).
    """
    states = reachable_states(automaton)
    if states is None:
        raise InputError(
            "the formula's automaton has too many reachable states (over 64) for a "
            "one-hot observation",
            file=file,
            field="observe_automaton",
        )
    return states


def automaton_features(index: Mapping[int, int], monitor: Monitor) -> list[float]:
    """The automaton part of an observation: ``monitor``'s state one-hot over the states of
    ``index`` (state -> position), then whether the trace so far is presumably accepted.
    """
    onehot = [0.0] * len(index)
    i = index.get(monitor.state)
    if i is not None:
        onehot[i] = 1.0
    return [*onehot, float(monitor.presumably)]
