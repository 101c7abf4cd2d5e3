"""The drone team as a PettingZoo ``ParallelEnv`` with run-time LTL monitoring.

The class docstring is the environment's spec. The parts: options (:mod:`envs.config`),
observation and action layout (:mod:`envs.spaces`), the PyBullet team (:mod:`envs.engine`),
atom values (:mod:`envs.monitoring`) and the finite-trace monitor (:mod:`planner.ltl`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from envs.config import EnvConfig
from envs.engine import TeamEngine
from envs.kinematic import KinematicEngine
from envs.monitoring import AtomMonitor
from envs.obstacles import insert_box, reset_obstacles
from envs.quadrotor import DroneState
from envs.rewards import EpisodeReward
from envs.spaces import (
    VERDICT_TEXT,
    TeamCommands,
    action_space,
    automaton_features,
    checked_actions,
    observation_space,
    one_hot_states,
    to_command,
)
from envs.team_obs import TeamObserver, team_infos
from planner.core.errors import InputError
from planner.core.geometry import lift_points
from planner.ltl import Monitor, Verdict, parse
from planner.ltl.ast import atoms as formula_atoms
from planner.scene import Scene, load_scene
from planner.world import World


class ParkRangersParallelEnv(ParallelEnv[str, np.ndarray, np.ndarray]):
    """Crazyflie-class quadrotors flying a park-rangers scene, one agent per scene robot.

    ## Description
    Each scene robot is a simulated Crazyflie 2.x (0.027 kg, PyBullet rigid body, per-rotor
    thrust ``rpm**2 * kf`` and yaw torque, no damping) in a world whose obstacles are the
    scene's solids as static collision bodies. At every control tick the spec atoms are
    evaluated from the drone positions (``envs.monitoring``) and fed to the finite-trace LTL
    monitor of the scene's formula (``planner.ltl.Monitor``).

    ## Agents
    ``possible_agents`` are the scene's robot names in scene order.

    ## Action Space
    ``Box`` float32, chosen by ``action_type``; out-of-range values are clipped, wrong shapes or
    non-finite values raise ``InputError`` naming the agent. A live agent missing from the
    actions dict holds (zero velocity / its current reference / hover rpm). With
    ``normalize_actions=True`` every action is in [-1, 1] (same shape), mapped to velocity
    ``vmax * a``, waypoint ``lo + (a + 1) / 2 * (hi - lo)`` (the bounds below), rpm
    ``14468 * (1 + 0.05 * a)`` (hover rpm; gym-pybullet-drones' mapping).

    | action_type | shape | range | meaning |
    |---|---|---|---|
    | ``velocity`` (default) | (3,) | [-vmax, vmax] m/s | target world velocity, tracked by the cascaded PID |
    | ``waypoint`` | (3,) | scene bounds (z in [0, 1] in 2D) | target position in m, approached at most ``vmax`` |
    | ``rpm`` | (4,) | [0, 21703] rpm | rotor speeds, rotors front-right, rear-right, rear-left, front-left |

    ## Observation Space
    ``Box`` float32 of length ``13 + k + 3``, every value clipped into the bounds:

    | index | observation | bounds |
    |---|---|---|
    | 0-2 | position (m, world frame; 2D scenes fly at z = 0.5) | scene bounds +- 1 m |
    | 3-5 | linear velocity (m/s) | +-20 |
    | 6-9 | attitude quaternion (x, y, z, w) | +-1 |
    | 10-12 | angular velocity (rad/s, world frame) | +-100 |
    | 13..13+k-1 | value of each spec atom naming this agent, sorted by text: 1 true, 0 false, 0.5 neither | [0, 1] |
    | next 3 | monitor verdict one-hot: SATISFIED, VIOLATED, INCONCLUSIVE | [0, 1] |
    | next n + 1 | with ``observe_automaton``: automaton state one-hot (n reachable states, ``automaton_states``), then 1 if the trace so far satisfies the formula | [0, 1] |
    | next 3 m | with ``observe_regions``: centre of each of the m spec regions (``target_regions``, sorted) minus the drone position, m (2D: z = 0) | +-(scene size + 2 m) |

    ## Rewards
    Shared by all live agents (``envs.rewards``; docs/running.md gives the formula): +1 at the
    step whose tick makes the verdict SATISFIED, -1 when it becomes VIOLATED before the end (a
    verdict already decided at reset is paid at the first step), at most once per episode. At
    the step limit the trace ends: the monitor is closed (``Monitor.finish()``) and the
    verdict becomes the finite-trace value, paid +1 if SATISFIED and 0 if VIOLATED.
    ``reward="automaton"`` adds potential-based shaping from the formula's automaton;
    ``collision_penalty`` is subtracted from a colliding agent's reward.

    ## Starting State
    The scene's robot starts (or ``reset(options={"start": {agent: position}})``), level, at
    rest, each coordinate jittered uniformly by up to ``start_noise`` m from the seed (a jitter
    into an obstacle or out of the bounds falls back to the start). The first monitor tick (0)
    is evaluated at reset.

    ## Episode End
    An agent terminates on a collision (a PyBullet contact with an obstacle or another drone,
    its path crossing an obstacle, or leaving the scene bounds); ``infos[agent]["collision"]``
    is then ``"obstacle <i>"``, ``"drone <name>"`` or ``"bounds"``, and its body is removed
    (its last position stays in ``positions()`` and the monitor). With
    ``terminate_on_verdict=True`` every agent terminates once the verdict is permanent. Every
    agent is truncated after ``max_steps`` control steps. Finished agents leave ``agents`` in
    the same step. ``infos[agent]``: ``{"atoms": {text: True|False|None} (every spec atom; one
    dict shared by the step's infos),
    "verdict": str, "presumably": bool (the LTLf value if the run ended now), "tick": int,
    "collision": str | None, "position": [..] (scene dims)}``.

    ## Arguments
    ``scene`` (path or ``planner.scene.Scene``), ``action_type="velocity"``, ``control_hz=48``,
    ``physics_hz=240`` (a multiple of ``control_hz``), ``max_steps=2400``, ``monitor_rays=64``,
    ``terminate_on_verdict=False``, ``wind=0.0`` (std of a seeded gust acceleration, m/s^2,
    Ornstein-Uhlenbeck with 1 s correlation, applied as a world-frame force), ``start_noise=0.0``
    (m), ``vmax=2.0`` (m/s), ``render_mode=None | "rgb_array" | "human"``,
    ``render_size=(320, 240)`` (W, H; ``human`` opens the PyBullet GUI, or runs DIRECT
    without a display, since PyBullet would end the process), ``camera="overview" | "chase"``
    (``rgb_array`` from TinyRenderer), ``seed=None`` (used by the first reset without a seed),
    ``reward="sparse" | "automaton"``, ``shaping_gamma=1.0``, ``collision_penalty=0.0``,
    ``observe_automaton=False``, ``observe_regions=False``, ``normalize_actions=False``,
    ``dynamics="pybullet" | "kinematic"`` (a point-mass team tracking the same actions with
    the same monitor and path checks, no physics step, attitude level: ``envs.kinematic``).

    ## Hooks (for execution and tests)
    ``positions()`` (every robot, scene dims), ``drone_state(agent)``, ``set_position(agent,
    p)`` and ``push(agent, dp)`` (teleport, fault injection), ``add_obstacle(box)`` (a solid box
    from now on; ``reset(options={"add_obstacles": [(tick, box)]})`` schedules them, and the
    next ``reset`` takes them out: ``envs.obstacles``), ``scene`` (with the added boxes),
    ``monitor`` (the current
    ``planner.ltl.Monitor``), ``atom_values`` (last tick), ``world`` (``planner.world.World``),
    ``sim_time`` (s), ``steps``, ``atom_monitor`` (``envs.monitoring.AtomMonitor``), ``config``
    (``envs.config.EnvConfig``), ``engine`` (``envs.engine.TeamEngine``, the PyBullet side).

    ## Version History
    * v0: initial version; the finite-trace value at the step limit, the automaton reward,
      observation and normalised-action options added without changing the defaults' layout.
    """

    metadata = {
        "name": "parkrangers_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 48,
        "is_parallelizable": True,
    }

    def __init__(
        self, scene: str | Path | Scene, *, config: EnvConfig | None = None, **options: Any
    ) -> None:
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        self._scene0 = self.scene  # without the boxes added at run time
        self.added_bodies: list[int] = []
        self._scheduled: dict[int, list] = {}
        if config is not None and options:
            raise TypeError("give either config or keyword options, not both")
        self.config = config if config is not None else EnvConfig(**options)
        self.render_mode = self.config.render_mode
        self.world = World(self.scene)
        self.formula = parse(self.scene.spec.formula)
        cfg = self.config
        self.atom_monitor = AtomMonitor(
            self.world, formula_atoms(self.formula), rays=cfg.monitor_rays
        )
        self._template = Monitor(self.formula)  # reset copies it: the automaton is built once
        self.automaton_states = (
            one_hot_states(self._template.automaton, file=self.scene.path)
            if cfg.observe_automaton
            else ()
        )
        self._state_index = {s: i for i, s in enumerate(self.automaton_states)}
        regions = {r.name: r.box for r in self.scene.regions}
        self.target_regions = tuple(sorted({a.b for a in self.atom_monitor.atoms} & set(regions)))
        self._centres = np.array(
            [regions[n].lifted().center for n in self.target_regions]
        ).reshape(-1, 3)
        self.possible_agents = [r.name for r in self.scene.robots]
        self._agent_set = frozenset(self.possible_agents)
        self.agents: list[str] = []
        engine = KinematicEngine if cfg.dynamics == "kinematic" else TeamEngine
        self.engine = engine(self.world, cfg)
        lo, hi = self.engine.bounds_lo, self.engine.bounds_hi
        self._mentions = {a: self.atom_monitor.mentions(a) for a in self.possible_agents}
        n_regions = len(self.target_regions) if cfg.observe_regions else 0
        self._obs_spaces = {
            a: observation_space(
                lo, hi, len(self._mentions[a]), n_states=len(self.automaton_states),
                n_regions=n_regions,
            )
            for a in self.possible_agents
        }
        act = action_space(
            cfg.action_type, cfg.vmax, lo=lo, hi=hi, normalized=cfg.normalize_actions
        )
        self._act_spaces = {a: act for a in self.possible_agents}
        extra = len(self.automaton_states) + 1 if cfg.observe_automaton else 0
        self._observer = TeamObserver(
            self.possible_agents, self._mentions, n_atoms=len(self.atom_monitor.atoms),
            obs_spaces=self._obs_spaces, n_extra=extra, n_regions=n_regions,
        )
        self._np_random: np.random.Generator | None = None
        self.monitor = self._template.copy()
        self.rewards = EpisodeReward(
            cfg.reward, gamma=cfg.shaping_gamma, collision_penalty=cfg.collision_penalty
        )
        self.atom_values: dict[str, bool | None] = {}
        self.sim_time = 0.0
        self.steps = 0
        self._collision: dict[str, str | None] = {}
        self._tick_values: tuple = ()  # (monitor, atom values) of the last tick

    # ----------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Box:
        """The agent's observation ``Box`` (the same object every call)."""
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        """The agent's action ``Box`` (the same object every call)."""
        return self._act_spaces[agent]

    # ------------------------------------------------------------------ reset
    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Start an episode: ``(observations, infos)`` for every agent.

        Args:
            seed: reseeds the env's ``np.random.Generator`` (start jitter, gusts, monitor rays).
            options: ``{"start": {agent: position}}`` overrides scene starts (scene dims);
                ``{"add_obstacles": [(tick, box), ...]}`` inserts solid boxes (``Box`` or
                ``(min, max)``, scene dims) before the control step that produces ``tick``
                (:meth:`add_obstacle`); boxes added in an earlier episode are taken out.
        """
        self._scheduled = reset_obstacles(self, self._scene0, options)
        if seed is None and self._np_random is None:
            seed = self.config.seed
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        rng = self._np_random
        self.atom_monitor.reset(int(rng.integers(2**62)))
        given = dict((options or {}).get("start", {}))
        starts = {
            r.name: self.engine.start_position(r.name, given.get(r.name, r.start), rng)
            for r in self.scene.robots
        }
        self.engine.reset(starts)
        self.agents = list(self.possible_agents)
        self._collision = {a: None for a in self.possible_agents}
        self.monitor = self._template.copy()
        self.sim_time, self.steps, self._tick_values = 0.0, 0, ()
        self._tick()
        self.rewards.reset(self.monitor)
        verdict = VERDICT_TEXT[self.monitor.verdict]
        return self._observe_all(self.agents, verdict), self._infos(self.agents, verdict)

    # ------------------------------------------------------------------- step
    def step(self, actions: dict[str, Any]) -> tuple[
        dict[str, np.ndarray],
        dict[str, float],
        dict[str, bool],
        dict[str, bool],
        dict[str, dict],
    ]:
        """One control step (``physics_hz / control_hz`` physics steps) and one monitor tick.

        Returns ``(observations, rewards, terminations, truncations, infos)`` keyed by the
        agents live before the step; finished agents leave ``agents``.
        """
        if not self._agent_set.issuperset(actions):
            name = next(n for n in actions if n not in self._agent_set)
            raise InputError(
                f"unknown agent {name!r} (agents: {self.possible_agents})", field="actions"
            )
        live = list(self.agents)
        if not live:
            return {}, {}, {}, {}, {}
        if self._scheduled:
            for box in self._scheduled.pop(self.steps + 1, ()):
                self.add_obstacle(box)
        hits = self.engine.step(self._commands(live, actions), self.possible_agents, self._rng())
        cfg, self.steps = self.config, self.steps + 1
        self.sim_time = self.steps * cfg.control_dt
        self._tick()
        mon = self.monitor
        truncate = self.steps >= cfg.max_steps
        decided = mon.verdict != Verdict.INCONCLUSIVE
        if truncate and not decided:  # the trace ends here: its finite-trace value
            mon.finish()
        self.rewards.tick(mon, closed=truncate and not decided)
        decided = decided and cfg.terminate_on_verdict
        self._collision.update(hits)  # the live agents' entries were None
        rew, term, trunc = self.rewards.outcomes(live, hits, truncate=truncate, decided=decided)
        verdict = VERDICT_TEXT[mon.verdict]
        obs, infos = self._observe_all(live, verdict), self._infos(live, verdict)
        for a in hits:
            self.engine.remove(a)
        if hits or truncate or decided:
            self.agents = [a for a in live if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, infos

    def _commands(self, live: list[str], actions: dict[str, Any]) -> TeamCommands | dict:
        """The checked actions of the live agents in physical units (None: hold)."""
        got = checked_actions(live, actions, self._act_spaces[live[0]])
        if not self.config.normalize_actions:
            return got
        lo, hi = self.engine.bounds_lo, self.engine.bounds_hi
        kind, vmax = self.config.action_type, self.config.vmax
        return {
            a: None if c is None else to_command(kind, c, vmax=vmax, lo=lo, hi=hi)
            for a, c in got.items()
        }

    def _rng(self) -> np.random.Generator:
        if self._np_random is None:
            raise RuntimeError("call reset() before step()")
        return self._np_random

    # ------------------------------------------------------------- monitoring
    def _tick(self) -> None:
        pos = self.engine.pos  # the team in scene dims (a 3D team: the array itself)
        team = pos if pos.shape[1] == self.world.dimensions else pos[:, : self.world.dimensions]
        self.atom_values = values = self.atom_monitor.evaluate_team(team)
        now = (self.monitor, tuple(values.values()))
        same, self._tick_values = now == self._tick_values, now  # the monitor read them last
        self.monitor.step(values, unchanged=same)

    def _observe_all(self, live: list[str], verdict: str) -> dict[str, np.ndarray]:
        e, mon, cfg = self.engine, self.monitor, self.config
        extra = automaton_features(self._state_index, mon) if cfg.observe_automaton else []
        offsets = None
        if cfg.observe_regions:
            offsets = self._centres[None, :, :] - e.pos[:, None, :]
        return self._observer.observe(
            live, team=(e.pos, e.vel, e.quat, e.ang_vel), values=self._tick_values[1],
            verdict=verdict, extra=extra, offsets=offsets,
        )

    def _infos(self, live: list[str], verdict: str) -> dict[str, dict]:
        """Every live agent's info (their ``atoms`` dicts are one copy, made per step)."""
        mon, dims, pos = self.monitor, self.world.dimensions, self.engine.pos
        at = (pos if dims == pos.shape[1] else pos[:, :dims]).tolist()
        if live != self.possible_agents:  # the rows of the live ones (rows: scene order)
            at = [at[self.engine.rows[a]] for a in live]
        return team_infos(
            live, at, self._collision, atoms=dict(self.atom_values), verdict=verdict,
            presumably=bool(mon.presumably), tick=mon.ticks - 1,
        )

    # ------------------------------------------------- hooks for execution/
    def positions(self) -> dict[str, np.ndarray]:
        """Every robot's position (scene dims, float64); a crashed drone keeps its last one."""
        at = self.engine.pos[:, : self.world.dimensions].copy()
        return dict(zip(self.possible_agents, at))

    def drone_state(self, agent: str) -> DroneState:
        """Full kinematic state (3D) of a drone at the last control tick."""
        return self.engine.state[agent]

    def set_position(self, agent: str, position: object) -> None:
        """Teleport a live drone (keeps attitude and velocity; the controller's reference moves
        with it). Takes effect in the physics now and in the monitor at the next tick.
        """
        if agent not in self.agents:
            raise InputError(f"{agent!r} is not a live agent (live: {self.agents})", field="agent")
        dims = self.world.dimensions
        q = np.asarray(position, dtype=np.float64)
        if q.shape != (dims,) or not np.all(np.isfinite(q)):
            raise InputError(
                f"position of {agent!r} must be {dims} finite numbers, got {position}",
                field="position",
            )
        self.engine.teleport(agent, lift_points(q[None, :])[0] if dims == 2 else q)

    def add_obstacle(self, box: object) -> None:
        """Insert a solid box (``Box`` or ``(min, max)``, scene dims) now (:mod:`envs.obstacles`)."""
        insert_box(self, box)  # type: ignore[arg-type]

    def push(self, agent: str, displacement: object) -> None:
        """Teleport a live drone by ``displacement`` (scene dims, m): fault injection."""
        d = np.asarray(displacement, dtype=np.float64)
        self.set_position(agent, self.positions()[agent] + d)

    # ---------------------------------------------------------------- render
    def render(self) -> np.ndarray | None:
        """An (H, W, 3) uint8 frame in ``rgb_array`` mode, else None (the GUI draws itself)."""
        if self.render_mode != "rgb_array":
            return None
        lo, hi = self.engine.bounds_lo, self.engine.bounds_hi
        if self.config.camera == "chase" and self.agents:
            target, dist = self.engine.state[self.agents[0]].pos, 1.5
        else:
            target, dist = (lo + hi) / 2.0, 0.9 * float(np.linalg.norm(hi - lo))
        return self.engine.image(target, dist)

    def close(self) -> None:
        """Release the PyBullet client (idempotent)."""
        engine = getattr(self, "engine", None)  # __init__ may have failed before the engine
        if engine is not None:
            engine.close()
