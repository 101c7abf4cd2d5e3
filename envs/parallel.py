"""The drone team as a PettingZoo ``ParallelEnv`` with run-time LTL monitoring."""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Any

import numpy as np
import pybullet as p
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from envs.control import PIDController, Reference, clip_rpm
from envs.monitoring import AtomMonitor, encode_value
from envs.quadrotor import HOVER_RPM, MASS, MAX_RPM, DroneState, Quadrotor
from envs.world_bodies import build_bodies, camera_image, connect
from planner.core.errors import InputError
from planner.core.geometry import lift_points
from planner.ltl import Monitor, Verdict, parse
from planner.ltl.ast import atoms as formula_atoms
from planner.scene import Scene, load_scene
from planner.world import World

ACTION_TYPES = ("velocity", "waypoint", "rpm")
VERDICTS = ("SATISFIED", "VIOLATED", "INCONCLUSIVE")
VEL_LIMIT = 20.0  # m/s, observation bound
ANG_LIMIT = 100.0  # rad/s, observation bound
POS_MARGIN = 1.0  # m, observation bound beyond the scene bounds


class ParkRangersParallelEnv(ParallelEnv):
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
    actions dict holds (zero velocity / its current reference / hover rpm).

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
    | last 3 | monitor verdict one-hot: SATISFIED, VIOLATED, INCONCLUSIVE | [0, 1] |

    ## Rewards
    Shared by all live agents: +1 at the step whose tick makes the verdict SATISFIED, -1 when
    it becomes VIOLATED (a verdict already decided at reset is paid at the first step), 0
    otherwise; at most once per episode, since both verdicts are permanent.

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
    the same step. ``infos[agent]``: ``{"atoms": {text: True|False|None} (every spec atom),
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
    (``rgb_array`` from TinyRenderer), ``seed=None`` (used by the first reset without a seed).

    ## Hooks (for execution and tests)
    ``positions()`` (every robot, scene dims), ``drone_state(agent)``, ``set_position(agent,
    p)`` and ``push(agent, dp)`` (teleport, fault injection), ``monitor`` (the current
    ``planner.ltl.Monitor``), ``atom_values`` (last tick), ``world`` (``planner.world.World``),
    ``sim_time`` (s), ``steps``, ``atom_monitor`` (``envs.monitoring.AtomMonitor``).

    ## Version History
    * v0: initial version.
    """

    metadata = {
        "name": "parkrangers_v0",
        "render_modes": ["human", "rgb_array"],
        "render_fps": 48,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        scene: str | Path | Scene,
        *,
        action_type: str = "velocity",
        control_hz: int = 48,
        physics_hz: int = 240,
        max_steps: int = 2400,
        monitor_rays: int = 64,
        terminate_on_verdict: bool = False,
        wind: float = 0.0,
        start_noise: float = 0.0,
        vmax: float = 2.0,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (320, 240),
        camera: str = "overview",
        seed: int | None = None,
    ) -> None:
        self.scene = scene if isinstance(scene, Scene) else load_scene(scene)
        _check_options(
            action_type,
            control_hz,
            physics_hz,
            max_steps,
            wind,
            start_noise,
            vmax,
            render_mode,
            camera,
        )
        self.action_type = action_type
        self.control_hz, self.physics_hz = int(control_hz), int(physics_hz)
        self.control_dt = 1.0 / self.control_hz
        self.substeps = self.physics_hz // self.control_hz
        self.max_steps = int(max_steps)
        self.terminate_on_verdict = bool(terminate_on_verdict)
        self.wind, self.start_noise, self.vmax = float(wind), float(start_noise), float(vmax)
        self.render_mode, self.render_size, self.camera = render_mode, render_size, camera
        self._seed = seed
        self.world = World(self.scene)
        self.dims = self.scene.dimensions
        self.formula = parse(self.scene.spec.formula)
        self.atom_monitor = AtomMonitor(self.world, formula_atoms(self.formula), rays=monitor_rays)
        self.possible_agents = [r.name for r in self.scene.robots]
        self.agents: list[str] = []
        b = self.scene.bounds.lifted()
        self.bounds_lo, self.bounds_hi = b.lo_arr, b.hi_arr
        self._mentions = {a: self.atom_monitor.mentions(a) for a in self.possible_agents}
        self._obs_spaces = {a: self._make_obs_space(a) for a in self.possible_agents}
        act = self._make_action_space()
        self._act_spaces = {a: act for a in self.possible_agents}
        self._client = connect(gui=render_mode == "human")
        p.setGravity(0.0, 0.0, -9.8, physicsClientId=self._client)
        p.setTimeStep(1.0 / self.physics_hz, physicsClientId=self._client)
        self._obstacles = build_bodies(self._client, self.world.solids, visual=True)
        self._drones: dict[str, Quadrotor] = {}
        self._bodies: dict[int, str] = {}
        self._state: dict[str, DroneState] = {}
        self._np_random: np.random.Generator | None = None
        self.monitor = Monitor(self.formula)
        self.atom_values: dict[str, bool | None] = {}
        self.sim_time = 0.0
        self.steps = 0
        self._collision: dict[str, str | None] = {}

    # ----------------------------------------------------------------- spaces
    def observation_space(self, agent: str) -> spaces.Box:
        return self._obs_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._act_spaces[agent]

    def _make_obs_space(self, agent: str) -> spaces.Box:
        k = len(self._mentions[agent])
        lo = np.concatenate(
            [
                self.bounds_lo - POS_MARGIN,
                np.full(3, -VEL_LIMIT),
                -np.ones(4),
                np.full(3, -ANG_LIMIT),
                np.zeros(k + 3),
            ]
        )
        hi = np.concatenate(
            [
                self.bounds_hi + POS_MARGIN,
                np.full(3, VEL_LIMIT),
                np.ones(4),
                np.full(3, ANG_LIMIT),
                np.ones(k + 3),
            ]
        )
        return spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)

    def _make_action_space(self) -> spaces.Box:
        if self.action_type == "velocity":
            return spaces.Box(-self.vmax, self.vmax, (3,), dtype=np.float32)
        if self.action_type == "waypoint":
            return spaces.Box(
                self.bounds_lo.astype(np.float32),
                self.bounds_hi.astype(np.float32),
                dtype=np.float32,
            )
        return spaces.Box(0.0, MAX_RPM, (4,), dtype=np.float32)

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | None = None, options: dict | None = None):
        """Start an episode: ``(observations, infos)`` for every agent.

        Args:
            seed: reseeds the env's ``np.random.Generator`` (start jitter, gusts, monitor rays).
            options: ``{"start": {agent: position}}`` overrides scene starts (scene dims).
        """
        if seed is None and self._np_random is None:
            seed = self._seed
        if seed is not None or self._np_random is None:
            self._np_random, _ = seeding.np_random(seed)
        rng = self._np_random
        self.atom_monitor.reset(int(rng.integers(2**62)))
        starts = dict((options or {}).get("start", {}))
        for drone in self._drones.values():
            drone.remove()
        self._drones, self._bodies, self._state = {}, {}, {}
        self._ctl: dict[str, PIDController] = {}
        self._ref: dict[str, Reference] = {}
        for robot in self.scene.robots:
            pos = self._start(robot.name, starts.get(robot.name, robot.start), rng)
            drone = Quadrotor(self._client, pos)
            self._drones[robot.name] = drone
            self._bodies[drone.body] = robot.name
            self._ctl[robot.name] = PIDController(self.control_dt)
            self._ref[robot.name] = Reference(pos, self.control_dt)
            self._state[robot.name] = drone.state()
        self._gust = {a: np.zeros(3) for a in self.possible_agents}
        self.agents = list(self.possible_agents)
        self._collision = {a: None for a in self.possible_agents}
        self.monitor = Monitor(self.formula)
        self._rewarded: set[str] = set()
        self.sim_time, self.steps = 0.0, 0
        self._tick()
        return ({a: self._observe(a) for a in self.agents}, {a: self._info(a) for a in self.agents})

    def _start(self, agent: str, start, rng: np.random.Generator) -> np.ndarray:
        base = np.asarray(start, dtype=np.float64)
        if base.shape != (self.dims,) or not np.all(np.isfinite(base)):
            raise InputError(
                f"start of {agent!r} must be {self.dims} finite numbers, got {start}",
                field="options.start",
            )
        pos = lift_points(base[None, :])[0]
        if self.start_noise > 0.0:
            jitter = pos + rng.uniform(-self.start_noise, self.start_noise, 3)
            if self.dims == 2:
                jitter[2] = pos[2]
            inside = np.all(jitter > self.bounds_lo) and np.all(jitter < self.bounds_hi)
            if inside and not self.world.contains(jitter[None, : self.dims])[0]:
                pos = jitter
        return pos

    # ------------------------------------------------------------------- step
    def step(self, actions: dict[str, Any]):
        """One control step (``physics_hz / control_hz`` physics steps) and one monitor tick.

        Returns ``(observations, rewards, terminations, truncations, infos)`` keyed by the
        agents live before the step; finished agents leave ``agents``.
        """
        for name in actions:
            if name not in self.possible_agents:
                raise InputError(
                    f"unknown agent {name!r} (agents: {self.possible_agents})", field="actions"
                )
        live = list(self.agents)
        if not live:
            return {}, {}, {}, {}, {}
        checked = {a: self._check_action(a, actions.get(a)) for a in live}  # all before any
        for a in live:
            self._command(a, checked[a])
        forces = self._wind_forces(live)
        prev = {a: self._state[a].pos for a in live}
        hits: dict[str, str] = {}
        for _ in range(self.substeps):
            for a in live:
                self._drones[a].apply_forces(forces.get(a))
            p.stepSimulation(physicsClientId=self._client)
            self._contacts(hits)
        self.sim_time = (self.steps + 1) * self.control_dt
        self.steps += 1
        for a in live:
            self._state[a] = self._drones[a].state()
        self._check_paths(live, prev, hits)
        self._tick()
        verdict = self.monitor.verdict
        reward = 0.0
        if verdict != Verdict.INCONCLUSIVE and verdict.value not in self._rewarded:
            reward = 1.0 if verdict == Verdict.SATISFIED else -1.0
            self._rewarded.add(verdict.value)
        decided = self.terminate_on_verdict and verdict != Verdict.INCONCLUSIVE
        truncate = self.steps >= self.max_steps
        obs, rew, term, trunc, infos = {}, {}, {}, {}, {}
        for a in live:
            self._collision[a] = hits.get(a)
            obs[a] = self._observe(a)
            rew[a] = reward
            term[a] = a in hits or decided
            trunc[a] = truncate and not term[a]
            infos[a] = self._info(a)
        for a in hits:
            drone = self._drones.pop(a)
            del self._bodies[drone.body]
            drone.remove()
        self.agents = [a for a in live if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, infos

    def _check_action(self, agent: str, action) -> np.ndarray | None:
        if action is None:
            return None
        space = self._act_spaces[agent]
        try:
            arr = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise InputError(
                f"action of {agent!r} is not numeric: {action!r}", field="actions"
            ) from exc
        if arr.shape != space.shape:
            raise InputError(
                f"action of {agent!r} must have shape {space.shape}, got {arr.shape}",
                field="actions",
            )
        if not np.all(np.isfinite(arr)):
            raise InputError(
                f"action of {agent!r} must be finite, got {arr.tolist()}", field="actions"
            )
        return np.clip(arr, space.low.astype(np.float64), space.high.astype(np.float64))

    def _command(self, agent: str, action: np.ndarray | None) -> None:
        st, ref, drone = self._state[agent], self._ref[agent], self._drones[agent]
        if self.action_type == "rpm":
            drone.set_rpm(clip_rpm(action) if action is not None else np.full(4, HOVER_RPM))
            return
        if self.action_type == "velocity":
            ref.velocity(np.zeros(3) if action is None else action, st.pos)
        elif action is not None:
            ref.waypoint(action, st.pos, vmax=self.vmax)
        else:
            ref.velocity(np.zeros(3), st.pos)
        drone.set_rpm(self._ctl[agent].compute(st, ref.pos, ref.vel, target_acc=ref.acc))

    def _wind_forces(self, live: list[str]) -> dict[str, np.ndarray]:
        if self.wind <= 0.0:
            return {}
        decay = np.exp(-self.control_dt / 1.0)
        kick = self.wind * np.sqrt(1.0 - decay**2)
        out = {}
        for a in self.possible_agents:  # fixed draw order: seeded, independent of deaths
            self._gust[a] = self._gust[a] * decay + kick * self._np_random.standard_normal(3)
            if a in live:
                out[a] = self._gust[a] * MASS
        return out

    def _contacts(self, hits: dict[str, str]) -> None:
        """Record the first contact of every drone in the last physics step (one query)."""
        for c in p.getContactPoints(physicsClientId=self._client):
            for me, other in ((c[1], c[2]), (c[2], c[1])):
                agent = self._bodies.get(me)
                if agent is None or agent in hits:
                    continue
                if other in self._obstacles:
                    hits[agent] = self._obstacles[other]
                elif other in self._bodies:
                    hits[agent] = f"drone {self._bodies[other]}"

    def _check_paths(self, live: list[str], prev: dict[str, np.ndarray], hits: dict) -> None:
        for a in live:
            q = self._state[a].pos
            if a not in hits and (np.any(q < self.bounds_lo) or np.any(q > self.bounds_hi)):
                hits[a] = "bounds"
        todo = [a for a in live if a not in hits]
        if not todo or not self.world.solids:
            return
        P = np.array([prev[a][: self.dims] for a in todo])
        Q = np.array([self._state[a].pos[: self.dims] for a in todo])
        blocked = np.asarray(self.world.segments_blocked(P, Q), dtype=bool)
        for a, flag, p0, q0 in zip(todo, blocked, P, Q):
            if flag and self.world.segment_blocked(p0, q0):
                solid = self.world.solid_at_segment(p0, q0)
                hits[a] = f"obstacle {solid}" if solid is not None else "obstacle"

    # ------------------------------------------------------------- monitoring
    def _tick(self) -> None:
        self.atom_values = self.atom_monitor.evaluate(self.positions())
        self.monitor.step(self.atom_values)

    def _observe(self, agent: str) -> np.ndarray:
        st = self._state[agent]
        vals = [
            encode_value(self.atom_values[self.atom_monitor.texts[i]])
            for i in self._mentions[agent]
        ]
        onehot = [1.0 if self.monitor.verdict.value == v else 0.0 for v in VERDICTS]
        raw = np.concatenate([st.pos, st.vel, st.quat, st.ang_vel, vals, onehot])
        space = self._obs_spaces[agent]
        return np.clip(raw.astype(np.float32), space.low, space.high)

    def _info(self, agent: str) -> dict:
        return {
            "atoms": dict(self.atom_values),
            "verdict": self.monitor.verdict.value,
            "presumably": bool(self.monitor.presumably),
            "tick": self.monitor.ticks - 1,
            "collision": self._collision.get(agent),
            "position": [float(v) for v in self._state[agent].pos[: self.dims]],
        }

    # ------------------------------------------------- hooks for execution/
    def positions(self) -> dict[str, np.ndarray]:
        """Every robot's position (scene dims, float64); a crashed drone keeps its last one."""
        return {a: self._state[a].pos[: self.dims].copy() for a in self.possible_agents}

    def drone_state(self, agent: str) -> DroneState:
        """Full kinematic state (3D) of a drone at the last control tick."""
        return self._state[agent]

    def set_position(self, agent: str, position) -> None:
        """Teleport a live drone (keeps attitude and velocity; the controller's reference moves
        with it). Takes effect in the physics now and in the monitor at the next tick."""
        if agent not in self.agents:
            raise InputError(f"{agent!r} is not a live agent (live: {self.agents})", field="agent")
        q = np.asarray(position, dtype=np.float64)
        if q.shape != (self.dims,) or not np.all(np.isfinite(q)):
            raise InputError(
                f"position of {agent!r} must be {self.dims} finite numbers, got {position}",
                field="position",
            )
        pos = lift_points(q[None, :])[0] if self.dims == 2 else q
        self._drones[agent].teleport(pos)
        self._ref[agent].reset(pos)
        self._state[agent] = self._drones[agent].state()

    def push(self, agent: str, displacement) -> None:
        """Teleport a live drone by ``displacement`` (scene dims, m): fault injection."""
        d = np.asarray(displacement, dtype=np.float64)
        self.set_position(agent, self.positions()[agent] + d)

    # ---------------------------------------------------------------- render
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        lo, hi = self.bounds_lo, self.bounds_hi
        if self.camera == "chase" and self.agents:
            target, dist = self._state[self.agents[0]].pos, 1.5
        else:
            target, dist = (lo + hi) / 2.0, 0.9 * float(np.linalg.norm(hi - lo))
        return camera_image(self._client, target, dist, size=self.render_size, far=4 * dist + 10)

    def close(self) -> None:
        if getattr(self, "_client", None) is not None:
            with contextlib.suppress(p.error):
                p.disconnect(physicsClientId=self._client)
            self._client = None


def _check_options(
    action_type, control_hz, physics_hz, max_steps, wind, start_noise, vmax, render_mode, camera
) -> None:
    def bad(field: str, what: str) -> None:
        raise InputError(what, field=field)

    if action_type not in ACTION_TYPES:
        bad("action_type", f"must be one of {ACTION_TYPES}, got {action_type!r}")
    if int(control_hz) <= 0 or int(physics_hz) <= 0 or int(physics_hz) % int(control_hz):
        bad(
            "control_hz",
            f"physics_hz ({physics_hz}) must be a positive multiple of control_hz ({control_hz})",
        )
    if int(max_steps) <= 0:
        bad("max_steps", f"must be positive, got {max_steps}")
    for field, v in (("wind", wind), ("start_noise", start_noise)):
        if not np.isfinite(v) or v < 0:
            bad(field, f"must be a finite number >= 0, got {v}")
    if not np.isfinite(vmax) or vmax <= 0:
        bad("vmax", f"must be positive, got {vmax}")
    if render_mode not in (None, "human", "rgb_array"):
        bad("render_mode", f"must be None, 'human' or 'rgb_array', got {render_mode!r}")
    if camera not in ("overview", "chase"):
        bad("camera", f"must be 'overview' or 'chase', got {camera!r}")
