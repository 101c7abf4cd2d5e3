"""Plan -> per-robot reference trajectory that realises the planned cell trace.

The planner proves its spec for one interleaving: within a plan step k -> k+1 the robots move
one at a time, in the order of the plan's ``robots`` list; a robot that keeps its cell holds
still. This module turns the plan's cells into straight legs that respect that order:

* a robot whose cell changes flies from where it is (inside its step-k cell) to a point of the
  shared face (kept ``margin`` away from the face's edges), then ``depth`` past the face into its
  step-(k+1) cell, and parks there for ``dwell`` seconds before the next robot starts;
* every leg lies in one closed convex cell, so the reference never leaves the planned cells
  (during a crossing: the union of the two cells);
* each leg has a trapezoidal speed profile (``cruise`` m/s, ``accel`` m/s^2) and starts and
  ends at rest, so a tracking controller can follow it closely around corners.

Positions are in scene dimensions (2 or 3 coordinates), float64, metres; times in seconds.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from planner.core.errors import PlanFileError
from planner.core.geometry import Box


@dataclass(frozen=True, slots=True, kw_only=True)
class Leg:
    """One straight piece of a robot's reference, flown from rest to rest.

    Attributes:
        robot: the robot flying it.
        step: the plan transition it belongs to (k for k -> k+1).
        p0, p1: (d,) float64 end points in m.
        t0, t1: start and end time in s (a dwell is a leg with ``p0 == p1``).
        cells: the planned cells the robot may occupy meanwhile (one, or two while crossing).
    """

    robot: str
    step: int
    p0: np.ndarray
    p1: np.ndarray
    t0: float
    t1: float
    cells: tuple[Box, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Reference:
    """Target position and velocity of one robot at one instant: (d,) float64 each."""

    position: np.ndarray
    velocity: np.ndarray
    cells: tuple[Box, ...]


@dataclass(frozen=True, slots=True, kw_only=True)
class Trajectory:
    """Reference trajectory of a whole team (see the module docstring).

    Attributes:
        robots: robot names in plan order (the order robots move within a step).
        dims: 2 or 3.
        cells: per plan step, each robot's planned cell (``len(cells) == steps + 1``).
        legs: per robot, its legs in time order (dwells included).
        step_times: (steps + 1,) float64: ``step_times[k]`` is when configuration k is reached.
        duration: time in s at which the last configuration is reached.
    """

    robots: tuple[str, ...]
    dims: int
    cells: tuple[Mapping[str, Box], ...]
    legs: Mapping[str, tuple[Leg, ...]]
    step_times: np.ndarray
    duration: float
    cruise: float = 2.0
    accel: float = 2.0
    _starts: Mapping[str, np.ndarray] = field(default_factory=dict, repr=False)
    _t0s: Mapping[str, list[float]] = field(default_factory=dict, repr=False)

    @property
    def steps(self) -> int:
        """Number of plan transitions."""
        return len(self.cells) - 1

    def step_at(self, t: float) -> int:
        """The plan step being flown at time ``t``: k while moving from configuration k to k+1."""
        k = int(np.searchsorted(self.step_times, t, side="right")) - 1
        return max(0, min(k, self.steps))

    def reference(self, robot: str, t: float) -> Reference:
        """Target position, velocity and planned cells of ``robot`` at time ``t`` (s)."""
        legs = self.legs[robot]
        i = bisect.bisect_right(self._t0s[robot], t) - 1  # last leg started at or before t
        if i < 0:  # has not moved yet: holds its start in its step-0 cell
            return Reference(
                position=self._starts[robot].copy(),
                velocity=np.zeros(self.dims),
                cells=(self.cells[0][robot],),
            )
        leg = legs[i]
        if t >= leg.t1:  # finished that leg, waiting for others: holds in the leg's end cell
            return Reference(
                position=leg.p1.copy(), velocity=np.zeros(self.dims), cells=(leg.cells[-1],)
            )
        length = float(np.linalg.norm(leg.p1 - leg.p0))
        if length == 0.0:
            return Reference(position=leg.p0.copy(), velocity=np.zeros(self.dims), cells=leg.cells)
        s, v = _trapezoid(length, t - leg.t0, vmax=self.cruise, amax=self.accel)
        u = (leg.p1 - leg.p0) / length
        return Reference(position=leg.p0 + u * s, velocity=u * v, cells=leg.cells)

    def planned_cells(self, robot: str, t: float) -> tuple[Box, ...]:
        """The cells ``robot`` is planned to occupy at ``t`` (two while it crosses a face)."""
        return self.reference(robot, t).cells


def _trapezoid(length: float, t: float, *, vmax: float, amax: float) -> tuple[float, float]:
    """Distance travelled and speed at time t on a rest-to-rest trapezoidal profile."""
    if length <= 0.0:
        return 0.0, 0.0
    total = leg_duration(length, vmax, amax)
    t = min(max(t, 0.0), total)
    ta = vmax / amax
    if length < vmax * ta:  # triangular profile: never reaches cruise speed
        ta = math.sqrt(length / amax)
        vpeak = amax * ta
    else:
        vpeak = vmax
    tc = total - 2.0 * ta
    if t < ta:
        return 0.5 * amax * t * t, amax * t
    if t < ta + tc:
        return 0.5 * vpeak * ta + vpeak * (t - ta), vpeak
    rem = total - t
    return length - 0.5 * amax * rem * rem, amax * rem


def leg_duration(length: float, vmax: float, amax: float) -> float:
    """Time in s to fly ``length`` m from rest to rest with speed <= vmax and |accel| <= amax."""
    if length <= 0.0:
        return 0.0
    if length < vmax * vmax / amax:
        return 2.0 * math.sqrt(length / amax)
    return length / vmax + vmax / amax


def _shrink_ranges(box: Box, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-axis range of the box shrunk by min(margin, extent / 4) on each side."""
    m = np.minimum(margin, box.size / 4.0)
    return box.lo_arr + m, box.hi_arr - m


def crossing_points(
    a: Box, b: Box, p: np.ndarray, *, margin: float = 0.25, depth: float = 0.5
) -> tuple[np.ndarray, np.ndarray]:
    """Where to cross from cell ``a`` into the face-adjacent cell ``b`` starting at ``p``.

    Returns:
        (f, q): f on the shared face, as close to p as the face shrunk by ``margin`` allows;
        q inside b, ``depth`` (at most half b's extent) past the face and ``margin`` clear of
        b's other faces. Both (d,) float64.

    Raises:
        PlanFileError: the cells do not share a face of positive area.
    """
    face = a.shared_face(b)
    if face is None:
        raise PlanFileError(f"cells {a.to_json()} and {b.to_json()} share no face")
    axis = int(np.argmin(face.size))  # the face is flat along its normal axis
    lo_a, hi_a = _shrink_ranges(a, margin)
    lo_b, hi_b = _shrink_ranges(b, margin)
    lo = np.maximum(np.maximum(lo_a, lo_b), face.lo_arr)
    hi = np.minimum(np.minimum(hi_a, hi_b), face.hi_arr)
    f = np.clip(np.asarray(p, dtype=np.float64), face.lo_arr, face.hi_arr)
    for i in range(a.dims):
        if i == axis:
            f[i] = face.lo[i]
        elif lo[i] <= hi[i]:
            f[i] = min(max(f[i], lo[i]), hi[i])
        else:  # a sliver of a face: cross at its middle
            f[i] = 0.5 * (face.lo[i] + face.hi[i])
    sign = 1.0 if b.center[axis] > face.lo[axis] else -1.0
    d = min(depth, 0.5 * float(b.size[axis]))
    q = f.copy()
    q[axis] = f[axis] + sign * d
    q = np.clip(q, lo_b, hi_b)
    q[axis] = f[axis] + sign * d  # the normal axis keeps its depth even in a thin cell
    return f, q


def parse_cells(plan: Mapping, dims: int) -> tuple[tuple[str, ...], tuple[dict[str, Box], ...]]:
    """Robots and per-step cells of a ``parkrangers-plan/1`` dict.

    Raises:
        PlanFileError: missing or malformed ``robots`` / ``cells``.
    """
    robots = plan.get("robots")
    cells = plan.get("cells")
    if not isinstance(robots, list) or not robots or not all(isinstance(r, str) for r in robots):
        raise PlanFileError("must be a non-empty list of robot names", field="robots")
    if not isinstance(cells, list) or not cells:
        raise PlanFileError("must be a non-empty list of steps", field="cells")
    out = []
    for k, step in enumerate(cells):
        row = {}
        for r in robots:
            try:
                c = step[r]
                box = Box.of(c["min"], c["max"])
            except (KeyError, TypeError, ValueError) as exc:
                raise PlanFileError(f"bad cell ({exc})", field=f"cells[{k}].{r}") from None
            if box.dims != dims:
                raise PlanFileError(
                    f"expected {dims} coordinates, got {box.dims}", field=f"cells[{k}].{r}"
                )
            row[r] = box
        out.append(row)
    return tuple(robots), tuple(out)


def build_trajectory(
    plan: Mapping,
    starts: Mapping[str, Sequence[float] | np.ndarray],
    *,
    cruise: float = 2.0,
    accel: float = 2.0,
    margin: float = 0.25,
    depth: float = 0.5,
    dwell: float = 0.25,
) -> Trajectory:
    """The team's reference trajectory for a plan (see the module docstring).

    Args:
        plan: a ``parkrangers-plan/1`` dict with status ``found``.
        starts: robot -> (d,) start position in m (inside its step-0 cell).
        cruise: cruise speed in m/s.
        accel: acceleration limit in m/s^2.
        margin: clearance in m from cell faces other than the one being crossed (at most a
            quarter of the cell's extent).
        depth: how far in m past a face a robot parks in its new cell (at most half the cell).
        dwell: pause in s after each move, before the next robot starts.

    Raises:
        PlanFileError: malformed cells, or consecutive cells of a robot neither equal nor
            face-adjacent.
    """
    if cruise <= 0 or accel <= 0:
        raise ValueError(f"cruise and accel must be positive, got {cruise}, {accel}")
    some_start = next(iter(starts.values()))
    dims = len(some_start)
    robots, cells = parse_cells(plan, dims)
    pos = {r: np.asarray(starts[r], dtype=np.float64) for r in robots}
    legs: dict[str, list[Leg]] = {r: [] for r in robots}
    t = 0.0
    step_times = [0.0]
    for k in range(len(cells) - 1):
        for r in robots:
            a, b = cells[k][r], cells[k + 1][r]
            if a == b:
                continue
            if a.shared_face(b) is None:
                raise PlanFileError(
                    f"robot {r}: cells {a.to_json()} and {b.to_json()} are neither equal nor "
                    "face-adjacent",
                    field=f"cells[{k + 1}].{r}",
                )
            f, q = crossing_points(a, b, pos[r], margin=margin, depth=depth)
            move = _move_legs(
                r, k, (pos[r], f, q), cells=(a, b), t=t, speed=(cruise, accel), dwell=dwell
            )
            legs[r] += move
            t, pos[r] = move[-1].t1, q
        step_times.append(t)
    return Trajectory(
        robots=robots,
        dims=dims,
        cells=cells,
        legs={r: tuple(v) for r, v in legs.items()},
        step_times=np.asarray(step_times, dtype=np.float64),
        duration=t,
        cruise=cruise,
        accel=accel,
        _starts={r: np.asarray(starts[r], dtype=np.float64) for r in robots},
        _t0s={r: [leg.t0 for leg in v] for r, v in legs.items()},
    )


def _move_legs(
    robot: str,
    step: int,
    points: tuple[np.ndarray, np.ndarray, np.ndarray],
    *,
    cells: tuple[Box, Box],
    t: float,
    speed: tuple[float, float],
    dwell: float,
) -> list[Leg]:
    """The legs of one move from time ``t``: start -> face point -> parking point (``points``,
    at ``speed`` = (cruise, accel)), then ``dwell`` s parked in the new cell.
    """
    out = []
    for p0, p1 in zip(points, points[1:]):
        dt = leg_duration(float(np.linalg.norm(p1 - p0)), *speed)
        out.append(
            Leg(robot=robot, step=step, p0=p0.copy(), p1=p1.copy(), t0=t, t1=t + dt, cells=cells)
        )
        t += dt
    if dwell > 0:
        q = points[-1]
        out.append(
            Leg(robot=robot, step=step, p0=q.copy(), p1=q.copy(), t0=t, t1=t + dwell, cells=cells[1:])
        )
    return out


def box_distance(box: Box, p) -> float:
    """Euclidean distance in m from point p to the closed box (0 inside)."""
    p = np.asarray(p, dtype=np.float64)[: box.dims]
    gap = np.maximum(np.maximum(box.lo_arr - p, p - box.hi_arr), 0.0)
    return float(np.linalg.norm(gap))


def excursion(cells: Sequence[Box], p) -> float:
    """Distance in m from p to the union of ``cells`` (0 inside one of them)."""
    return min(box_distance(c, p) for c in cells)
