"""The PettingZoo form vectorised for RL: N envs x their agents as one Gymnasium vector env.

SuperSuit's ``pettingzoo_env_to_vec_env_v1`` turns a ``ParallelEnv`` whose agents share one
observation and one action space into a vector env with one row per agent, and its
``ProcConcatVec`` / ``ConcatVecEnv`` stack N of those (in child processes or in this one).
SuperSuit's vector form needs every agent present at every step; here a drone that has
finished (a collision) stays as a row through :class:`FixedAgents` (zero observation, zero
reward, its termination repeated) until the episode ends for all, when the vector env resets
that copy. Each copy is built from the scene in its own process, with its own PyBullet client.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import numpy as np
from pettingzoo.utils.wrappers import BaseParallelWrapper

from envs.parallel import ParkRangersParallelEnv
from planner.core.errors import InputError
from planner.scene import Scene


class FixedAgents(BaseParallelWrapper):
    """Every possible agent at every step: a finished agent (crashed, or ended) is reported
    with a zero observation, reward 0, its last termination and truncation and an empty info
    until every agent has finished (then ``agents`` is empty, as in the env itself).

    Args:
        env: a :class:`~envs.parallel.ParkRangersParallelEnv`.
    """

    def __init__(self, env: ParkRangersParallelEnv) -> None:
        super().__init__(env)
        self._ended: dict[str, tuple[bool, bool]] = {}

    def reset(self, seed: int | None = None, options: dict | None = None):
        """The env's reset (every agent is live after it)."""
        self._ended = {}
        obs, infos = self.env.reset(seed=seed, options=options)
        self.agents = list(self.env.agents)
        return obs, infos

    def step(self, actions: dict):
        """The env's step for its live agents, the finished ones filled in."""
        live = list(self.env.agents)
        obs, rew, term, trunc, infos = self.env.step({a: actions[a] for a in live if a in actions})
        for a in self.env.possible_agents:
            if a in obs:
                if term[a] or trunc[a]:
                    self._ended[a] = (term[a], trunc[a])
                continue
            obs[a] = np.zeros(self.observation_space(a).shape, dtype=np.float32)
            rew[a] = 0.0
            term[a], trunc[a] = self._ended.get(a, (True, False))
            infos[a] = {}
        self.agents = list(self.env.possible_agents) if self.env.agents else []
        order = self.env.possible_agents
        return tuple({a: part[a] for a in order} for part in (obs, rew, term, trunc, infos))


def _markov_copy(scene: str | Path | Scene | None, options: dict[str, Any]):
    """One copy: the env, :class:`FixedAgents`, SuperSuit's one-row-per-agent vector form."""
    from supersuit.vector import MarkovVectorEnv  # optional dependency (the test extra)

    from envs import parallel_env

    return MarkovVectorEnv(FixedAgents(parallel_env(scene, **options)))


def pettingzoo_vector_env(
    n: int, scene: str | Path | Scene | None = None, *, processes: bool = True, **options: Any
):
    """``n`` copies of the PettingZoo form as one SuperSuit vector env with ``n * agents``
    rows (copy i's agents are rows ``i * agents`` to ``(i + 1) * agents - 1``, in scene robot
    order); ``processes`` runs each copy in its own process (``ProcConcatVec``), else all in
    this one (``ConcatVecEnv``). ``reset(seed=s)`` seeds copy i with ``s + i``; a copy whose
    agents have all finished is reset (without a seed) in the same step.

    Raises:
        InputError: ``n`` < 1, SuperSuit is not installed, or the agents' observation spaces
            differ (they name different numbers of atoms).
    """
    try:
        from supersuit.vector import ConcatVecEnv, ProcConcatVec
    except ImportError as exc:
        raise InputError(
            "needs SuperSuit (pip install supersuit, or the test extra)", field="supersuit"
        ) from exc
    if int(n) < 1:
        raise InputError(f"must be at least 1, got {n}", field="n")
    from envs import parallel_env

    probe = parallel_env(scene, **options)
    agents = probe.possible_agents
    shapes = {a: probe.observation_space(a).shape for a in agents}
    obs_space, act_space = probe.observation_space(agents[0]), probe.action_space(agents[0])
    meta = probe.metadata
    probe.close()
    if len(set(shapes.values())) > 1:
        raise InputError(
            f"the agents' observations differ in shape ({shapes}): SuperSuit's vector form "
            "needs one shape for all",
            field="scene",
        )
    make = functools.partial(_markov_copy, scene, options)
    if not processes:
        return ConcatVecEnv([make] * int(n), obs_space, act_space)
    single = functools.partial(ConcatVecEnv, [make])
    return ProcConcatVec([single] * int(n), obs_space, act_space, int(n) * len(agents), meta)
