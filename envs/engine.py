"""The PyBullet side of a drone team: bodies, control, gusts, contacts, path checks, camera.

One :class:`TeamEngine` per environment owns a PyBullet client (DIRECT unless the GUI is
asked for), the scene's solids as static bodies, per drone a :class:`Quadrotor`, and the
team's cascaded PID controller and references (one row per drone, :mod:`envs.control`).
Randomness (start jitter, gusts) comes from the generator the environment passes in, drawn in
a fixed order. A drone whose step stays in a box clear of every solid's bounding box skips the
path-crossing test (its answer there is known: free).
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence

import numpy as np
import pybullet as p

from envs.config import EnvConfig
from envs.control import TeamPID, TeamReference, clip_rpm
from envs.quadrotor import HOVER_RPM, MASS, DroneState, Quadrotor
from envs.world_bodies import build_bodies, camera_image, connect
from planner.core.errors import InputError
from planner.core.geometry import lift_points
from planner.world import World

GUST_TIME = 1.0  # s, correlation time of the Ornstein-Uhlenbeck gusts
CLEAR = 0.5  # m, half-size of the box around a drone tried as clear of every solid's bounds


class TeamEngine:
    """The simulated team in one scene.

    Args:
        world: the scene's World (its solids become static collision bodies).
        config: the environment options.

    Attributes:
        dims: the scene's dimensions (2 or 3); 2D drones fly at z = 0.5.
        bounds_lo, bounds_hi: (3,) float64 lifted scene bounds.
        state: agent -> its DroneState at the last control tick (kept after a crash).
    """

    def __init__(self, world: World, config: EnvConfig) -> None:
        self.world = world
        self.config = config
        self.dims = world.dimensions
        b = world.scene.bounds.lifted()
        self.bounds_lo, self.bounds_hi = b.lo_arr, b.hi_arr
        self.client: int | None = connect(gui=config.render_mode == "human")
        p.setGravity(0.0, 0.0, -9.8, physicsClientId=self.client)
        p.setTimeStep(1.0 / config.physics_hz, physicsClientId=self.client)
        self.obstacles = build_bodies(self.client, world.solids, visual=True)
        self.drones: dict[str, Quadrotor] = {}
        self.bodies: dict[int, str] = {}
        self.state: dict[str, DroneState] = {}
        self.rows: dict[str, int] = {}  # agent -> its row in the controller and reference
        self.controller = TeamPID(0, config.control_dt)
        self.reference = TeamReference(np.zeros((0, 3)), config.control_dt)
        self.gusts: dict[str, np.ndarray] = {}
        d = self.dims  # solid bounding boxes in scene dims (2D: their x-y footprint)
        self._solid_lo = np.array([s.lo[:d] for s in world.solids]).reshape(-1, d)
        self._solid_hi = np.array([s.hi[:d] for s in world.solids]).reshape(-1, d)
        self._clear: dict[str, tuple[list[float], list[float]]] = {}

    # ------------------------------------------------------------------ episode
    def reset(self, starts: Mapping[str, np.ndarray]) -> None:
        """Remove every drone and place one at rest per agent at its (3,) start position."""
        for drone in self.drones.values():
            drone.remove()
        self.drones, self.bodies, self.state = {}, {}, {}
        dt = self.config.control_dt
        self.rows = {a: i for i, a in enumerate(starts)}
        self.controller = TeamPID(len(starts), dt)
        self.reference = TeamReference([starts[a] for a in starts], dt)
        for agent, pos in starts.items():
            drone = Quadrotor(self._client(), pos)
            self.drones[agent] = drone
            self.bodies[drone.body] = agent
            self.state[agent] = drone.state()
        self.gusts = {a: np.zeros(3) for a in starts}
        self._clear = {}

    def start_position(self, agent: str, start: object, rng: np.random.Generator) -> np.ndarray:
        """(3,) start of a drone: ``start`` (scene dims) lifted, jittered by ``start_noise``
        unless the jitter leaves the bounds or enters an obstacle.

        Raises:
            InputError: ``start`` is not ``dims`` finite numbers.
        """
        base = np.asarray(start, dtype=np.float64)
        if base.shape != (self.dims,) or not np.all(np.isfinite(base)):
            raise InputError(
                f"start of {agent!r} must be {self.dims} finite numbers, got {start}",
                field="options.start",
            )
        pos = lift_points(base[None, :])[0]
        noise = self.config.start_noise
        if noise > 0.0:
            jitter = pos + rng.uniform(-noise, noise, 3)
            if self.dims == 2:
                jitter[2] = pos[2]
            inside = np.all(jitter > self.bounds_lo) and np.all(jitter < self.bounds_hi)
            if inside and not self.world.contains(jitter[None, : self.dims])[0]:
                pos = jitter
        return pos

    # ------------------------------------------------------------------ one control step
    def step(
        self,
        commands: Mapping[str, np.ndarray | None],
        order: Sequence[str],
        rng: np.random.Generator,
    ) -> dict[str, str]:
        """Command the live drones, run ``substeps`` physics steps, read the new states.

        Args:
            commands: live agent -> checked action (None: hold).
            order: every agent in the fixed order of the gust draws.
            rng: the environment's generator (gusts).

        Returns:
            live agent -> what it collided with (``obstacle <i>``, ``drone <name>``, ``bounds``).
        """
        live = list(commands)
        self._command(commands)
        forces = self._wind_forces(live, order, rng)
        prev = {a: self.state[a].pos for a in live}
        hits: dict[str, str] = {}
        drones = [(self.drones[a], forces.get(a)) for a in live]
        for _ in range(self.config.substeps):
            for drone, force in drones:
                drone.apply_forces(force)
            p.stepSimulation(physicsClientId=self.client)
            self._contacts(hits)
        for a in live:
            self.state[a] = self.drones[a].state()
        self._check_paths(live, prev, hits)
        return hits

    def remove(self, agent: str) -> None:
        """Take a crashed drone's body out (its last state stays in ``state``)."""
        drone = self.drones.pop(agent)
        del self.bodies[drone.body]
        drone.remove()

    def _command(self, commands: Mapping[str, np.ndarray | None]) -> None:
        """Set every live drone's rotor speeds for the coming control step."""
        kind, live = self.config.action_type, list(commands)
        if kind == "rpm":
            for a in live:
                act = commands[a]
                self.drones[a].set_rpm(clip_rpm(act) if act is not None else np.full(4, HOVER_RPM))
            return
        rows, states = self._advance_references(commands)
        rpm = self.controller.compute(rows, states, self.reference)
        for a, r in zip(live, rpm):
            self.drones[a].set_rpm(r)

    def _advance_references(
        self, commands: Mapping[str, np.ndarray | None]
    ) -> tuple[np.ndarray, list[DroneState]]:
        """Move the live drones' references by their velocity or waypoint commands; returns
        their rows and states.
        """
        live, kind = list(commands), self.config.action_type
        rows = np.array([self.rows[a] for a in live], dtype=np.int64)
        states = [self.state[a] for a in live]
        here = np.array([s.pos for s in states])
        ref = self.reference
        if kind == "waypoint":
            way = np.array([commands[a] is not None for a in live])
            if way.any():
                targets = np.array([commands[a] for a in live if commands[a] is not None])
                ref.waypoint(rows[way], targets, here[way], vmax=self.config.vmax)
            if not way.all():
                ref.velocity(rows[~way], np.zeros((int((~way).sum()), 3)), here[~way])
        else:
            vel = [np.zeros(3) if commands[a] is None else commands[a] for a in live]
            ref.velocity(rows, np.array(vel, dtype=np.float64), here)
        return rows, states

    def _wind_forces(
        self, live: list[str], order: Sequence[str], rng: np.random.Generator
    ) -> dict[str, np.ndarray]:
        wind = self.config.wind
        if wind <= 0.0:
            return {}
        decay = np.exp(-self.config.control_dt / GUST_TIME)
        kick = wind * np.sqrt(1.0 - decay**2)
        out = {}
        for a in order:  # fixed draw order: seeded, independent of deaths
            self.gusts[a] = self.gusts[a] * decay + kick * rng.standard_normal(3)
            if a in live:
                out[a] = self.gusts[a] * MASS
        return out

    def _contacts(self, hits: dict[str, str]) -> None:
        """Record the first contact of every drone in the last physics step (one query)."""
        for c in p.getContactPoints(physicsClientId=self.client):
            for me, other in ((c[1], c[2]), (c[2], c[1])):
                agent = self.bodies.get(me)
                if agent is None or agent in hits:
                    continue
                if other in self.obstacles:
                    hits[agent] = self.obstacles[other]
                elif other in self.bodies:
                    hits[agent] = f"drone {self.bodies[other]}"

    def _check_paths(self, live: list[str], prev: dict[str, np.ndarray], hits: dict) -> None:
        for a in live:
            q = self.state[a].pos
            if a not in hits and ((q < self.bounds_lo).any() or (q > self.bounds_hi).any()):
                hits[a] = "bounds"
        if not self.world.solids:
            return
        d = self.dims
        todo = [a for a in live if a not in hits and not self._inside_clear(a, prev[a][:d])]
        if not todo:
            return
        P = np.array([prev[a][:d] for a in todo])
        Q = np.array([self.state[a].pos[:d] for a in todo])
        blocked = np.asarray(self.world.segments_blocked(P, Q), dtype=bool)
        for a, flag, p0, q0 in zip(todo, blocked, P, Q):
            if flag and self.world.segment_blocked(p0, q0):
                solid = self.world.solid_at_segment(p0, q0)
                hits[a] = f"obstacle {solid}" if solid is not None else "obstacle"
            else:
                self._new_clear(a, q0)

    def _inside_clear(self, agent: str, p0: np.ndarray) -> bool:
        """Both ends of this step's path lie in the agent's clear box: the segment, inside
        the box, meets no solid (the box meets no solid's bounding box), as the exact test
        would find.
        """
        box = self._clear.get(agent)
        if box is None:
            return False
        lo, hi = box
        ends = (*p0.tolist(), *self.state[agent].pos[: self.dims].tolist())
        return all(low <= v <= high for v, low, high in zip(ends, lo + lo, hi + hi))

    def _new_clear(self, agent: str, q0: np.ndarray) -> None:
        """Remember a box around ``q0`` that meets no solid's bounding box, if there is one."""
        lo, hi = q0 - CLEAR, q0 + CLEAR
        near = np.all(self._solid_lo <= hi, axis=1) & np.all(self._solid_hi >= lo, axis=1)
        if near.any():
            self._clear.pop(agent, None)
        else:
            self._clear[agent] = (lo.tolist(), hi.tolist())

    # ------------------------------------------------------------------ hooks
    def teleport(self, agent: str, pos: np.ndarray) -> None:
        """Move a live drone to (3,) ``pos`` keeping attitude and velocity; the reference follows."""
        self.drones[agent].teleport(pos)
        self.reference.reset(self.rows[agent], pos)
        self.state[agent] = self.drones[agent].state()

    def image(self, target: np.ndarray, dist: float) -> np.ndarray:
        """An RGB frame (H, W, 3) uint8 looking at ``target`` from ``dist`` m."""
        return camera_image(
            self._client(), target, dist, size=self.config.render_size, far=4 * dist + 10
        )

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self.client is not None:
            with contextlib.suppress(p.error):
                p.disconnect(physicsClientId=self.client)
            self.client = None

    def _client(self) -> int:
        if self.client is None:
            raise RuntimeError("the environment is closed")
        return self.client
