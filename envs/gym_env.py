"""Single-agent Gymnasium view of the drone team: one policy controls every drone."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.config import require_default_scene
from envs.monitoring import AtomMonitor
from envs.parallel import ParkRangersParallelEnv
from planner.core.errors import InputError
from planner.ltl import Monitor
from planner.scene import Scene
from planner.world import World


class DronesGymEnv(gym.Env[np.ndarray, np.ndarray]):
    """Every drone of a park-rangers scene under one central policy (``parkrangers/Drones-v0``).

    ## Description
    A thin wrapper over :class:`envs.parallel.ParkRangersParallelEnv` (see its docstring for
    the physics and the monitor): actions and observations of all robots are stacked in scene
    robot order.

    ## Action Space
    ``Box`` float32 of shape ``(n_robots, k)``: row i is robot i's action for the chosen
    ``action_type`` (``velocity`` k=3 m/s, ``waypoint`` k=3 m, ``rpm`` k=4), in [-1, 1] with
    ``normalize_actions=True``.

    ## Observation Space
    ``Box`` float32: the per-robot observations concatenated in robot order (their lengths
    differ when robots name different numbers of atoms; ``obs_slices`` gives each robot's
    slice).

    | part | content |
    |---|---|
    | per robot | position (3), velocity (3), quaternion (4), angular velocity (3), its atoms (k), verdict one-hot (3), optional automaton one-hot + flag, optional region offsets |

    ## Rewards
    The team reward of :mod:`envs.rewards`: +1 when the monitor verdict becomes SATISFIED
    (at the step limit the trace is closed and its finite-trace value paid: +1 if it satisfies
    the formula, else 0), -1 when it becomes VIOLATED early; ``reward="automaton"`` adds the
    automaton's potential-based shaping, ``collision_penalty`` is subtracted on a collision.

    ## Starting State
    The scene's robot starts (jittered by ``start_noise``), level and at rest.

    ## Episode End
    Terminated when any drone collides (``info["collisions"]`` names it) or, with
    ``terminate_on_verdict=True``, when the verdict is permanent; truncated after
    ``max_steps`` control steps (the registration's ``max_episode_steps`` is the default
    2400: change the length with ``max_steps``, which also closes the trace).

    ## Arguments
    ``scene`` (path or Scene; default the shipped ``scenes/wildlife_count.toml``) and every
    keyword of :class:`~envs.parallel.ParkRangersParallelEnv`.

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 48}

    def __init__(
        self,
        scene: str | Path | Scene | None = None,
        *,
        render_mode: str | None = None,
        **options: Any,
    ) -> None:
        if scene is None:
            scene = require_default_scene()
        self.par = ParkRangersParallelEnv(scene, render_mode=render_mode, **options)
        self.render_mode = render_mode
        self.robots = list(self.par.possible_agents)
        acts = [self.par.action_space(a) for a in self.robots]
        self.action_space = spaces.Box(
            np.stack([s.low for s in acts]), np.stack([s.high for s in acts]), dtype=np.float32
        )
        obs = [self.par.observation_space(a) for a in self.robots]
        self.observation_space = spaces.Box(
            np.concatenate([s.low for s in obs]),
            np.concatenate([s.high for s in obs]),
            dtype=np.float32,
        )
        self._last: dict[str, np.ndarray] = {}
        self.obs_slices: dict[str, slice] = {}
        start = 0
        for a, s in zip(self.robots, obs):
            self.obs_slices[a] = slice(start, start + s.shape[0])
            start += s.shape[0]

    def reset(
        self, *, seed: int | None = None, options: dict | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: the stacked observation and the team info (see the class doc)."""
        super().reset(seed=seed)
        inner = int(self.np_random.integers(2**62))
        obs, infos = self.par.reset(seed=inner, options=options)
        self._last = dict(obs)
        return self._stack(self._last), self._info(infos)

    def step(self, action: object) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Apply row i of ``action`` to robot i for one control step."""
        arr = np.asarray(action, dtype=np.float64)
        if arr.shape != self.action_space.shape:
            raise InputError(
                f"action must have shape {self.action_space.shape}, got {arr.shape}",
                field="action",
            )
        live = list(self.par.agents)
        obs, rew, term, trunc, infos = self.par.step(
            {a: arr[i] for i, a in enumerate(self.robots) if a in live}
        )
        self._last.update(obs)
        terminated = any(term.values())
        truncated = (not terminated) and (any(trunc.values()) or not self.par.agents)
        collided = any(i["collision"] for i in infos.values())
        ended = terminated or truncated
        # a step after the end (no live drone) pays nothing
        reward = self.par.rewards.reward(ended=ended, collided=collided) if live else 0.0
        return self._stack(self._last), reward, terminated, truncated, self._info(infos)

    def _stack(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return np.concatenate([obs[a] for a in self.robots]).astype(np.float32)

    def _info(self, infos: dict[str, dict[str, Any]]) -> dict[str, Any]:
        par = self.par
        return {
            "atoms": dict(par.atom_values),
            "verdict": par.monitor.verdict.value,
            "tick": par.monitor.ticks - 1,
            "collisions": {a: i["collision"] for a, i in infos.items() if i["collision"]},
            "positions": {a: [float(v) for v in q] for a, q in par.positions().items()},
        }

    # hooks for execution/ (same meaning as on the parallel env)
    @property
    def world(self) -> World:
        """The scene's ``planner.world.World``."""
        return self.par.world

    @property
    def monitor(self) -> Monitor:
        """The current ``planner.ltl.Monitor``."""
        return self.par.monitor

    @property
    def atom_monitor(self) -> AtomMonitor:
        """The atom evaluator (``envs.monitoring.AtomMonitor``)."""
        return self.par.atom_monitor

    @property
    def atom_values(self) -> dict[str, bool | None]:
        """Atom values of the last tick."""
        return self.par.atom_values

    @property
    def sim_time(self) -> float:
        """Simulated time in s."""
        return self.par.sim_time

    def positions(self) -> dict[str, np.ndarray]:
        """Every robot's position (scene dims)."""
        return self.par.positions()

    def set_position(self, agent: str, position: object) -> None:
        """Teleport a live drone (as on the parallel env)."""
        self.par.set_position(agent, position)

    def push(self, agent: str, displacement: object) -> None:
        """Displace a live drone (as on the parallel env)."""
        self.par.push(agent, displacement)

    def render(self) -> np.ndarray | None:
        """The parallel env's frame."""
        return self.par.render()

    def close(self) -> None:
        """Release the simulator."""
        self.par.close()
