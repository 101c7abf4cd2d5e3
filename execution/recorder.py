"""What a flight records at every monitor tick, and the cell excursions computed from it.

:class:`Recorder` keeps, per tick, the time, the plan step, every robot's position, reference
and attitude, the planned cells at that instant and the atom values; :func:`excursions` measures
how far each robot strayed outside its planned cell(s) (``execution.rollout`` builds the run
report from both).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from envs.parallel import ParkRangersParallelEnv
from execution.trajectory import Trajectory, box_distance, excursion
from planner.core.geometry import Box


@dataclass(slots=True)
class Recorder:
    """Everything the report needs, recorded at every monitor tick.

    Args:
        env: the running environment (its ``unwrapped`` hooks are read).
        traj: the reference trajectory.
        dt: the control period in s.
    """

    env: ParkRangersParallelEnv
    traj: Trajectory
    dt: float
    robots: list[str] = field(init=False)
    ticks: list[float] = field(default_factory=list)
    steps: list[int] = field(default_factory=list)
    planned: list[dict[str, tuple[Box, ...]]] = field(default_factory=list)
    positions: dict[str, list[list[float]]] = field(init=False)
    reference: dict[str, list[np.ndarray]] = field(init=False)
    attitudes: dict[str, list[np.ndarray]] = field(init=False)
    atoms: dict[str, list[bool | None]] = field(init=False)
    trace: list[dict[str, bool | None]] = field(default_factory=list)
    collisions: list[dict] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.robots = list(self.env.possible_agents)
        self.positions = {r: [] for r in self.robots}
        self.reference = {r: [] for r in self.robots}
        self.attitudes = {r: [] for r in self.robots}
        self.atoms = {a: [] for a in self.env.atom_monitor.texts}

    def record(self, i: int) -> None:
        """Record tick ``i``: positions, references, attitudes, planned cells and atom values."""
        u, traj = self.env, self.traj
        t = i * self.dt
        pos = u.positions()
        self.ticks.append(round(t, 6))
        self.steps.append(traj.step_at(t + 1e-9))
        row = {}
        for r in self.robots:
            ref = traj.reference(r, t + 1e-9)
            row[r] = ref.cells
            self.positions[r].append([round(float(v), 5) for v in pos[r]])
            self.reference[r].append(ref.position)
            self.attitudes[r].append(np.asarray(u.drone_state(r).quat, dtype=np.float64))
        self.planned.append(row)
        vals = dict(u.atom_values)
        self.trace.append(vals)
        for a in self.atoms:
            self.atoms[a].append(vals.get(a))


def active_cells(cells: Sequence[Box], p) -> tuple[Box, ...]:
    """The planned cells that contain p, or the nearest one."""
    d = [box_distance(c, p) for c in cells]
    inside = tuple(c for c, v in zip(cells, d) if v == 0.0)
    return inside or (cells[int(np.argmin(d))],)


def excursions(
    rec: Recorder,
) -> tuple[dict[str, float], list[float], list[dict[str, tuple[Box, ...]]]]:
    """Per robot the largest distance outside its planned cells, per tick the worst robot's,
    and per tick the planned cells each robot is in (or nearest to).
    """
    exc = {r: 0.0 for r in rec.robots}
    series = []
    active = []
    for i in range(len(rec.ticks)):
        row = {}
        worst = 0.0
        for r in rec.robots:
            cells = rec.planned[i][r]
            p = rec.positions[r][i]
            e = excursion(cells, p)
            exc[r] = max(exc[r], e)
            worst = max(worst, e)
            row[r] = active_cells(cells, p)
        active.append(row)
        series.append(round(worst, 5))
    return exc, series, active
