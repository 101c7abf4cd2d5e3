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
from envs.kernels import in_boxes, quat_rot
from envs.quadrotor import HOVER_RPM, MASS, DroneState, Quadrotor, set_team_rpm
from envs.world_bodies import build_bodies, camera_image, connect
from planner.core.errors import InputError
from planner.core.geometry import lift_points
from planner.world import World

GUST_TIME = 1.0  # s, correlation time of the Ornstein-Uhlenbeck gusts
CLEAR = 0.5  # m, half-size of the box around a drone tried as clear of every solid's bounds
ZERO = np.zeros(3)
ALL = slice(None)  # the rows of the whole team, in order
Rows = np.ndarray | slice  # row numbers, or ALL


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
        self.rows: dict[str, int] = {}  # agent -> its row in the controller, reference, states
        self._order: list[str] = []  # the agents in row order
        self.state = TeamStates(self)
        self.controller = TeamPID(0, config.control_dt)
        self.reference = TeamReference(np.zeros((0, 3)), config.control_dt)
        self.gusts: dict[str, np.ndarray] = {}
        self._clear_lo = self._clear_hi = np.zeros((0, self.dims))  # per row; NaN: none
        self._clear_in = np.zeros(0, dtype=bool)
        self.use_world(world)
        self.pos = self.vel = self.ang_vel = np.zeros((0, 3))  # per row, at the last tick
        self.quat, self.rot = np.zeros((0, 4)), np.zeros((0, 3, 3))

    def use_world(self, world: World) -> None:
        """Check paths against ``world`` from now on (a box added at run time): its solids'
        bounding boxes, and no clear box remembered from the old world.
        """
        self.world = world
        d = self.dims  # solid bounding boxes in scene dims (2D: their x-y footprint)
        self._solid_lo = np.array([s.lo[:d] for s in world.solids]).reshape(-1, d)
        self._solid_hi = np.array([s.hi[:d] for s in world.solids]).reshape(-1, d)
        self._clear_lo = np.full_like(self._clear_lo, np.nan)
        self._clear_hi = np.full_like(self._clear_hi, np.nan)
        self._clear_in = np.zeros_like(self._clear_in)

    # ------------------------------------------------------------------ episode
    def reset(self, starts: Mapping[str, np.ndarray]) -> None:
        """Remove every drone and place one at rest per agent at its (3,) start position."""
        for drone in self.drones.values():
            drone.remove()
        self.drones, self.bodies = {}, {}
        dt, n = self.config.control_dt, len(starts)
        self.rows = {a: i for i, a in enumerate(starts)}
        self._order = list(starts)
        self.controller = TeamPID(n, dt)
        self.reference = TeamReference([starts[a] for a in starts], dt)
        self.pos, self.vel, self.ang_vel = np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        self.quat, self.rot = np.zeros((n, 4)), np.zeros((n, 3, 3))
        for agent, pos in starts.items():
            drone = Quadrotor(self._client(), pos)
            self.drones[agent] = drone
            self.bodies[drone.body] = agent
            self._store(self.rows[agent], drone.state())
        self.gusts = {a: np.zeros(3) for a in starts}
        self._clear_lo = np.full((n, self.dims), np.nan)
        self._clear_hi = np.full((n, self.dims), np.nan)
        self._clear_in = np.zeros(n, dtype=bool)  # the clear box lies inside the bounds

    def _store(self, row: int, st: DroneState) -> None:
        self.pos[row], self.vel[row], self.ang_vel[row] = st.pos, st.vel, st.ang_vel
        self.quat[row], self.rot[row] = st.quat, st.rot

    def rows_of(self, agents: Sequence[str]) -> Rows:
        """The rows of ``agents``: (m,) int64, or ``slice(None)`` when they are every row in
        order (the team arrays are then used whole: no gathers).
        """
        if list(agents) == self._order:
            return ALL
        return np.array([self.rows[a] for a in agents], dtype=np.int64)

    def row_indices(self, rows: Rows) -> np.ndarray:
        """(m,) int64 row numbers of ``rows``."""
        return self.reference.row_numbers(rows)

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
        rows = self.rows_of(live)
        self._command(commands, rows)
        forces = self._wind_forces(live, order, rng)
        prev = self.pos[rows].copy()
        hits: dict[str, str] = {}
        client = self.client
        calls = [c for a in live for c in self.drones[a].force_calls()]  # rotor forces, yaw
        winds = [(self.drones[a], forces[a]) for a in live if a in forces]
        step = p.stepSimulation
        for _ in range(self.config.substeps):
            for call in calls:
                call()
            for drone, gust in winds:
                drone.apply_gust(gust)
            step(physicsClientId=client)
            self._contacts(hits)
        self._read_states(live, rows)
        self._check_paths(live, rows, prev=prev, hits=hits)
        return hits

    def _read_states(self, live: list[str], rows: Rows) -> None:
        """Read the live drones' states into their rows (one array for the team)."""
        client, drones = self.client, self.drones
        flat: list[float] = []
        for a in live:
            body = drones[a].body
            pos, quat = p.getBasePositionAndOrientation(body, physicsClientId=client)
            vel, ang = p.getBaseVelocity(body, physicsClientId=client)
            flat += (*pos, *quat, *vel, *ang)
        s = np.array(flat, dtype=np.float64).reshape(len(live), 13)
        self.pos[rows], self.quat[rows] = s[:, :3], s[:, 3:7]
        self.vel[rows], self.ang_vel[rows] = s[:, 7:10], s[:, 10:]
        rot = np.empty((len(live), 3, 3))
        quat_rot(s[:, 3:7], rot)
        self.rot[rows] = rot

    def remove(self, agent: str) -> None:
        """Take a crashed drone's body out (its last state stays in ``state``)."""
        drone = self.drones.pop(agent)
        del self.bodies[drone.body]
        drone.remove()

    def _command(self, commands: Mapping[str, np.ndarray | None], rows: Rows) -> None:
        """Set every live drone's rotor speeds for the coming control step."""
        kind, live = self.config.action_type, list(commands)
        if kind == "rpm":
            for a in live:
                act = commands[a]
                self.drones[a].set_rpm(clip_rpm(act) if act is not None else np.full(4, HOVER_RPM))
            return
        self._advance_references(commands, rows)
        rpm = self.controller.compute(
            rows, self.reference, pos=self.pos[rows], vel=self.vel[rows], rot=self.rot[rows],
            ang_vel=self.ang_vel[rows],
        )
        set_team_rpm([self.drones[a] for a in live], rpm)

    def _advance_references(
        self, commands: Mapping[str, np.ndarray | None], rows: Rows
    ) -> None:
        """Move the live drones' references (rows ``rows``) by their velocity or waypoint
        commands.
        """
        live, kind = list(commands), self.config.action_type
        here = self.pos[rows]
        ref = self.reference
        if kind == "waypoint":
            way = np.array([commands[a] is not None for a in live])
            if way.any():
                targets = np.array([commands[a] for a in live if commands[a] is not None])
                idx = self.row_indices(rows)
                ref.waypoint(idx[way], targets, here[way], vmax=self.config.vmax)
            if not way.all():
                idx = self.row_indices(rows)
                ref.velocity(idx[~way], np.zeros((int((~way).sum()), 3)), here[~way])
        else:
            team = getattr(commands, "team", None)  # envs.spaces.TeamCommands: one array
            if team is None:
                team = np.array(
                    [ZERO if (c := commands[a]) is None else c for a in live], dtype=np.float64
                )
            ref.velocity(rows, team, here)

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

    def _check_paths(
        self, live: list[str], rows: Rows, *, prev: np.ndarray, hits: dict
    ) -> None:
        """Bounds and path-crossing checks of this step (``prev``: the rows' positions before
        it). A path whose both ends lie in the drone's clear box (a box meeting no solid's
        bounding box) meets no solid, as the exact test would find; it is not tested. The
        start lies in the box whenever there is one (the box is made around the end of a
        step, kept while the ends stay in it, and forgotten when the drone is moved), so
        only the end is tested against it.
        """
        q = self.pos[rows]
        d = self.dims
        qd = q[:, :d] if d < 3 else q
        inside, clear_in = np.empty(len(qd), dtype=bool), self._clear_in[rows]
        # both ends in the clear box, which lies inside the bounds: free, and in bounds
        if in_boxes(qd, self._clear_lo[rows], self._clear_hi[rows], clear_in, inside):
            return
        rest = (~(inside & clear_in)).nonzero()[0].tolist()
        out = np.asarray(((q[rest] < self.bounds_lo) | (q[rest] > self.bounds_hi)).any(axis=1))
        for i, o in zip(rest, out.tolist()):
            if o:
                hits.setdefault(live[i], "bounds")
        if not self.world.solids:
            return
        todo = [i for i in rest if not inside[i] and live[i] not in hits]
        if not todo:
            return
        a, b = prev[todo, :d], qd[todo]
        blocked = np.asarray(self.world.segments_blocked(a, b), dtype=bool)
        for i, flag, p0, q0 in zip(todo, blocked, a, b):
            if flag and self.world.segment_blocked(p0, q0):
                solid = self.world.solid_at_segment(p0, q0)
                hits[live[i]] = f"obstacle {solid}" if solid is not None else "obstacle"
            else:
                self._new_clear(int(self.row_indices(rows)[i]), q0)

    def _new_clear(self, row: int, q0: np.ndarray) -> None:
        """Remember a box around ``q0`` that meets no solid's bounding box, if there is one
        (and whether it lies inside the scene bounds).
        """
        lo, hi = q0 - CLEAR, q0 + CLEAR
        near = np.all(self._solid_lo <= hi, axis=1) & np.all(self._solid_hi >= lo, axis=1)
        if near.any():
            lo = hi = np.full(self.dims, np.nan)
        self._clear_lo[row], self._clear_hi[row] = lo, hi
        self._clear_in[row] = self.dims == 3 and bool(  # 2D: the box says nothing of the height
            (lo >= self.bounds_lo).all() and (hi <= self.bounds_hi).all()
        )

    def forget_clear(self, row: int) -> None:
        """Drop row ``row``'s clear box (its drone was moved: the box may not hold its start)."""
        self._clear_lo[row], self._clear_hi[row], self._clear_in[row] = np.nan, np.nan, False

    # ------------------------------------------------------------------ hooks
    def teleport(self, agent: str, pos: np.ndarray) -> None:
        """Move a live drone to (3,) ``pos`` keeping attitude and velocity; the reference follows."""
        self.drones[agent].teleport(pos)
        self.forget_clear(self.rows[agent])
        self.reference.reset(self.rows[agent], pos)
        self._store(self.rows[agent], self.drones[agent].state())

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


class TeamStates(Mapping[str, DroneState]):
    """agent -> its :class:`DroneState` at the last control tick (a copy of its rows in the
    engine's state arrays; a crashed drone keeps its last one).
    """

    def __init__(self, engine: TeamEngine) -> None:
        self._engine = engine

    def __getitem__(self, agent: str) -> DroneState:
        e = self._engine
        r = e.rows[agent]
        return DroneState(
            pos=e.pos[r].copy(), quat=e.quat[r].copy(), vel=e.vel[r].copy(),
            ang_vel=e.ang_vel[r].copy(), rot=e.rot[r].copy(),
        )

    def __iter__(self):
        return iter(self._engine.rows)

    def __len__(self) -> int:
        return len(self._engine.rows)
