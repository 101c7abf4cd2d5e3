"""The references of a closed-loop flight: plan versions one after the other, hovers between.

A :class:`Schedule` answers what :class:`execution.trajectory.Trajectory` answers (the
reference and planned cells of a robot at time t, the plan step, the duration), so the
tracking controller and the recorder read it unchanged. Version v starts at ``t0`` with its
own trajectory (time measured from ``t0``); a hover holds every robot where it was when the
hover began, in the cells it was planned to occupy then, while the planner works. Plan steps
count on from version to version (step k of a version that began at flown step s is s + k), so
the report's ``plan_step`` never decreases.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from execution.trajectory import Reference, Trajectory
from planner.core.geometry import Box


@dataclass(frozen=True, slots=True, kw_only=True)
class Segment:
    """One piece of a schedule: a plan version (``traj``) or a hover (``hold``)."""

    t0: float
    offset: int  # plan steps flown before this piece began
    traj: Trajectory | None = None
    hold: Mapping[str, np.ndarray] = field(default_factory=dict)
    cells: Mapping[str, tuple[Box, ...]] = field(default_factory=dict)


class Schedule:
    """Plan versions and hovers in time order (module docstring).

    Args:
        first: the first plan's trajectory (it begins at t = 0).
    """

    def __init__(self, first: Trajectory) -> None:
        self.robots = first.robots
        self.dims = first.dims
        self.segments: list[Segment] = [Segment(t0=0.0, offset=0, traj=first)]
        self.versions: list[Trajectory] = [first]

    def _at(self, t: float) -> Segment:
        for seg in reversed(self.segments):
            if t >= seg.t0:
                return seg
        return self.segments[0]

    @property
    def hovering(self) -> bool:
        """The last piece is a hover (a replan is under way or none was found)."""
        return self.segments[-1].traj is None

    @property
    def steps(self) -> int:
        """Plan steps of the whole schedule: those flown before the last version, plus its own
        (while hovering: of the version the hover interrupted).
        """
        last = next(seg for seg in reversed(self.segments) if seg.traj is not None)
        return last.offset + last.traj.steps  # type: ignore[union-attr]

    @property
    def duration(self) -> float:
        """When the last version's last configuration is reached (inf while hovering)."""
        last = self.segments[-1]
        return float("inf") if last.traj is None else last.t0 + last.traj.duration

    @property
    def cells(self) -> tuple[Mapping[str, Box], ...]:
        """Every version's planned cells per step, one after the other."""
        return tuple(row for traj in self.versions for row in traj.cells)

    def step_at(self, t: float) -> int:
        """The plan step being flown at ``t`` (counted over all versions)."""
        seg = self._at(t)
        return seg.offset + (seg.traj.step_at(t - seg.t0) if seg.traj is not None else 0)

    def reference(self, robot: str, t: float) -> Reference:
        """Target position, velocity and planned cells of ``robot`` at ``t``."""
        seg = self._at(t)
        if seg.traj is not None:
            return seg.traj.reference(robot, t - seg.t0)
        return Reference(
            position=np.asarray(seg.hold[robot], dtype=np.float64).copy(),
            velocity=np.zeros(self.dims),
            cells=seg.cells[robot],
        )

    def planned_cells(self, robot: str, t: float) -> tuple[Box, ...]:
        """The cells ``robot`` is planned to occupy at ``t``."""
        return self.reference(robot, t).cells

    def hover(self, t: float, positions: Mapping[str, np.ndarray]) -> None:
        """From ``t`` on, every robot holds ``positions`` (in the cells planned for it at t)."""
        cells = {r: self.reference(r, t).cells for r in self.robots}
        hold = {r: np.asarray(positions[r], dtype=np.float64)[: self.dims] for r in self.robots}
        self.segments.append(Segment(t0=t, offset=self.step_at(t), hold=hold, cells=cells))

    def fly(self, t: float, traj: Trajectory) -> None:
        """From ``t`` on, fly ``traj`` (a new plan version, its time counted from ``t``)."""
        self.segments.append(Segment(t0=t, offset=self.step_at(t), traj=traj))
        self.versions.append(traj)
