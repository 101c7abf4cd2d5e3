"""Every agent's observation and info in a few numpy calls per step (the layout of
:mod:`envs.spaces`, the same values as :func:`envs.spaces.observation` agent by agent).

One float64 source vector holds the whole team's state rows, the encoded atom values, the
verdict one-hot, the optional automaton part and the region offsets; each agent's
observation is a fixed gather of it, cast to float32 and clipped into its space.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from gymnasium import spaces

from envs.kernels import gather_clip, team_gather_clip
from envs.spaces import STATE_SIZE, VERDICTS

_CODE = {True: 1.0, False: 0.0, None: 0.5}  # envs.monitoring.encode_value


class TeamObserver:
    """Observations of a fixed team.

    Args:
        agents: every agent, in engine row order.
        mentions: agent -> indices of the atoms naming it (sorted atom order).
        n_atoms: number of atoms.
        obs_spaces: agent -> its observation ``Box``.
        n_extra: length of the automaton part (one-hot plus flag; 0 without it).
        n_regions: number of region offsets per agent (0 without them).
    """

    def __init__(
        self,
        agents: Sequence[str],
        mentions: dict[str, tuple[int, ...]],
        *,
        n_atoms: int,
        obs_spaces: dict[str, spaces.Box],
        n_extra: int = 0,
        n_regions: int = 0,
    ) -> None:
        n = len(agents)
        self.n_atoms = n_atoms
        atoms0 = STATE_SIZE * n  # source: pos, vel, quat, ang_vel rows (3, 3, 4, 3 per agent) first
        verdict0 = atoms0 + n_atoms
        extra0 = verdict0 + len(VERDICTS)
        regions0 = extra0 + n_extra
        self.index: dict[str, np.ndarray] = {}
        for r, a in enumerate(agents):
            state = [3 * r + k for k in range(3)]
            state += [3 * n + 3 * r + k for k in range(3)]
            state += [6 * n + 4 * r + k for k in range(4)]
            state += [10 * n + 3 * r + k for k in range(3)]
            parts = [
                state,
                [atoms0 + i for i in mentions[a]],
                list(range(verdict0, extra0)),
                list(range(extra0, regions0)),
                list(range(regions0 + 3 * n_regions * r, regions0 + 3 * n_regions * (r + 1))),
            ]
            self.index[a] = np.array([i for part in parts for i in part], dtype=np.int64)
        self.spaces = obs_spaces
        self._stacked: dict[tuple[str, ...], tuple | None] = {}
        self._flags: dict[tuple, np.ndarray] = {}  # (values, verdict, extra) -> their codes

    def observe(
        self,
        live: Sequence[str],
        *,
        team: Sequence[np.ndarray],
        values: Sequence[bool | None],
        verdict: str,
        extra: Sequence[float] = (),
        offsets: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """Observations of the ``live`` agents.

        Args:
            live: the agents to observe.
            team: the engine's (n, 3) positions, (n, 3) velocities, (n, 4) quaternions and
                (n, 3) angular velocities.
            values: every atom's value, atom order.
            verdict: the monitor verdict's value.
            extra: the automaton one-hot and flag (empty without them).
            offsets: (n, m, 3) region centre minus position (None without them).
        """
        codes_of = (*values, verdict, *extra)
        flags = self._flags.get(codes_of)
        if flags is None:
            if len(self._flags) >= 4096:
                self._flags.clear()
            onehot = [1.0 if verdict == v else 0.0 for v in VERDICTS]
            codes = [*(_CODE[v] for v in values), *onehot, *extra]
            flags = self._flags[codes_of] = np.array(codes, dtype=np.float64)
        key = tuple(live)
        if key not in self._stacked:
            self._stacked[key] = self._stack(key)
        stacked = self._stacked[key]
        if stacked is not None and offsets is None:  # one kernel copies and gathers
            idx, low, high = stacked
            obs = np.empty(idx.shape, dtype=np.float32)  # fresh arrays every step
            pos, vel, quat, ang = team
            team_gather_clip(pos, vel, quat, ang, flags, idx, low, high, obs)
            return dict(zip(live, obs))
        parts = [*team, flags]
        if offsets is not None:
            parts.append(offsets)
        source = np.concatenate(parts, axis=None)  # each part flattened
        if stacked is None:  # the agents' observations differ in length
            out = {}
            for a in live:
                box = self.spaces[a]
                out[a] = np.minimum(np.maximum(source[self.index[a]].astype(np.float32), box.low),
                                    box.high)
            return out
        idx, low, high = stacked
        obs = np.empty(idx.shape, dtype=np.float32)  # fresh arrays every step
        gather_clip(source, idx, low, high, obs)
        return dict(zip(live, obs))

    def _stack(self, live: tuple[str, ...]) -> tuple | None:
        if len({len(self.index[a]) for a in live}) != 1:
            return None
        idx = np.stack([self.index[a] for a in live])
        low = np.stack([self.spaces[a].low for a in live])
        high = np.stack([self.spaces[a].high for a in live])
        return idx, low, high


def team_infos(
    live: Sequence[str], at: list, collision: dict, *, atoms: dict, verdict: str,
    presumably: bool, tick: int,
) -> dict[str, dict]:
    """Every live agent's info (the env's docstring): a fresh dict each, sharing ``atoms``;
    ``at``: their positions (lists), ``collision``: agent -> what it hit (or None).
    """
    base = {"atoms": atoms, "verdict": verdict, "presumably": presumably, "tick": tick,
            "collision": None, "position": None}
    got, out = collision.get, {}
    for a, p in zip(live, at):  # a copy per agent, its two own entries set (order kept)
        info = out[a] = base.copy()
        info["collision"], info["position"] = got(a), p
    return out
