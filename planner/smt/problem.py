"""The planning problem handed to an SMT encoding, its outcome, and pure trace helpers.

Nothing here imports z3: the helpers (reachability, literal collection, states) are shared by
both encodings, the decoder and the refinement loop; the checks of a decoded plan (formula,
between-steps condition, separation) are in ``planner.smt.plancheck``.

States. A plan of K steps has the step states ``(k, 0)`` for k = 0..K. Between steps k and
k+1 the executor moves the robots one at a time in the order of ``Problem.robots``; the
intermediate state ``(k, j)`` (0 < j < n) has the first j robots at their step-(k+1) cells and
the others still at their step-k cells. ``(k, n)`` would be step k+1 itself.

Safe between steps. Literals are the NNF literals of the formula (an atom or a negated atom).
State m *dominates* state s when every literal true in s is true in m. A transition k -> k+1 is
safe when some split p in 0..n-1 has the intermediate states (k, 1..p) dominating step k and
(k, p+1..n-1) dominating step k+1. Then the executed trace is, literal by literal, at least as
good as a stutter of the plan's trace, so every X-free NNF formula that holds on the plan holds
during execution (NNF is monotone, X-free LTLf is stutter-invariant). ``X``/``WX`` count plan
steps; at run time ticks and sub-moves differ, so for formulas with X the condition is only the
plan-level guarantee.
"""

from __future__ import annotations

import enum
import functools
from collections import deque
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from planner.ltl.ast import (
    Atom,
    Formula,
    Not,
)

Literal = tuple[Atom, bool]  # (atom, positive)
State = tuple[int, int]  # (step k, robots moved j); j = 0 is the step state itself
Value = bool | None


class OutcomeStatus(enum.StrEnum):
    """Result of one SMT solve (a str: compares equal to its value)."""

    FOUND = "found"
    INFEASIBLE = "infeasible"  # no plan of the horizons tried
    UNKNOWN = "unknown"  # time limit


STATUSES = tuple(s.value for s in OutcomeStatus)


@dataclass(frozen=True, slots=True, kw_only=True)
class Problem:
    """A finite-horizon multi-robot planning problem over a cell graph.

    Attributes:
        robots: robot names; their order is the executor's move order within a step.
        horizon: maximum number of steps (transitions) H >= 1.
        formula: NNF formula (Const, Atom, Not(Atom), And, Or, X, WX, F, G, U, R).
        start: robot -> start cell id, or a tuple of admissible start cells (the start point
            lies on a boundary shared by several cells); the plan picks one.
        cells: robot -> allowed cells (free for the robot's radius; in optimistic problems also
            still-refinable mixed cells).
        neighbors: face-adjacent cells of a cell (filtered to each robot's allowed cells).
        atom_value: three-valued value of an atom given the cells of the robots it mentions
            (``{robot: cell}``); None = undetermined.
        pair_values: optional, for atoms over two robots: the labelled cell pairs
            ``{(cell_a, cell_b): value}``. Pairs not listed are undetermined (not labelled yet),
            which keeps robot-robot labelling lazy. Without it, atom_value is asked for every
            co-reachable pair.
        fixed: optional, for optimistic solving: ``fixed(atom, positive, cells)`` is True when
            the literal (``positive``: the atom, else its negation) is undetermined in these
            cells and no refinement can make it true (it then stays false, as pessimistically).
            Without it every undetermined literal is open.
        safe_between_steps: require the one-robot-at-a-time condition (module docstring).
        min_horizon: the shortest plan length to try (shorter ones are known to fail).
        exclusive: robots never share a cell, at steps >= 1 and in intermediate states (a robot
            moved earlier in a step never enters a cell a later robot has not left yet). Robots
            may share their start cell.
        exclusive_cells: optional restriction of ``exclusive`` to the cells it returns True
            for. Optimistic problems pass "cells at max depth": two robots in different children
            of a coarser cell share that cell, so only unsplittable cells keep the rule.
        overlaps: optional, for cells that may contain one another (octree nodes of several
            depths): the other cells whose interior meets a cell's. With ``exclusive``, two
            robots are never in overlapping cells either.
    """

    robots: tuple[str, ...]
    horizon: int
    formula: Formula
    start: Mapping[str, int | tuple[int, ...]]
    cells: Mapping[str, Sequence[int]]
    neighbors: Callable[[int], Iterable[int]]
    atom_value: Callable[[Atom, Mapping[str, int]], Value]
    pair_values: Callable[[Atom], Mapping[tuple[int, int], Value]] | None = None
    fixed: Callable[[Atom, bool, Mapping[str, int]], bool] | None = None
    safe_between_steps: bool = True
    exclusive: bool = True
    exclusive_cells: Callable[[int], bool] | None = None
    overlaps: Callable[[int], Iterable[int]] | None = None
    min_horizon: int = 1

    def __post_init__(self) -> None:
        if not self.robots or len(set(self.robots)) != len(self.robots):
            raise ValueError(f"robots must be distinct and non-empty, got {self.robots}")
        if self.horizon < 1:
            raise ValueError(f"horizon must be >= 1, got {self.horizon}")
        if not 1 <= self.min_horizon <= self.horizon:
            raise ValueError(f"min_horizon must be in 1..{self.horizon}, got {self.min_horizon}")
        for r in self.robots:
            if r not in self.start or r not in self.cells:
                raise ValueError(f"robot {r!r} needs a start and allowed cells")

    def starts(self, robot: str) -> tuple[int, ...]:
        s = self.start[robot]
        return (s,) if isinstance(s, int) else tuple(s)

    def is_open(self, atom: Atom, positive: bool, cells: Mapping[str, int]) -> bool:
        """Whether an undetermined literal may be assumed true (optimistic solving)."""
        return self.fixed is None or not self.fixed(atom, positive, cells)

    def keeps_apart(self, cell: int) -> bool:
        """Whether two robots must not share ``cell`` (when ``exclusive``)."""
        return self.exclusive and (self.exclusive_cells is None or self.exclusive_cells(cell))

    def clashes(self, cell: int) -> list[int]:
        """Cells no other robot may occupy while one is in ``cell`` (when ``exclusive``)."""
        if not self.exclusive:
            return []
        out = [cell] if self.keeps_apart(cell) else []
        return out + (list(self.overlaps(cell)) if self.overlaps is not None else [])

    def atom_robots(self, atom: Atom) -> tuple[str, ...]:
        """Robots an atom depends on: (a,) or (a, b) for robot-robot visibility."""
        if atom.pred == "visible" and atom.b in self.robots and atom.b != atom.a:
            return (atom.a, atom.b)
        return (atom.a,)

    def pair_table(self, atom: Atom, candidates: Mapping[str, Iterable[int]]) -> dict:
        """Values of a robot-robot atom per (cell of a, cell of b): ``pair_values`` when given
        (unlisted pairs are undetermined), else ``atom_value`` over the candidate cells.
        """
        if self.pair_values is not None:
            return dict(self.pair_values(atom))
        a, b = self.atom_robots(atom)
        return {
            (c1, c2): self.atom_value(atom, {a: c1, b: c2})
            for c1 in candidates[a]
            for c2 in candidates[b]
        }


@dataclass(frozen=True, slots=True, kw_only=True)
class Use:
    """An undetermined literal an optimistic plan assumed true, at one state."""

    state: State
    atom: Atom
    positive: bool
    cells: tuple[tuple[str, int], ...]  # (robot, cell) of the robots the atom mentions


@dataclass(frozen=True, slots=True, kw_only=True)
class Outcome:
    """Result of one SMT solve.

    Attributes:
        status: "found", "infeasible" (no plan of 1..H steps) or "unknown" (time limit).
        steps: robot -> cell for steps 0..K of the plan found (K = its length).
        used: undetermined literals the (optimistic) plan relies on, greedily minimised.
        horizon_tried: the last horizon checked.
        cells_in_smt: distinct cells that got an SMT position variable.
        time_s: wall time spent building and solving.
    """

    status: OutcomeStatus
    steps: list[dict[str, int]] = field(default_factory=list)
    used: list[Use] = field(default_factory=list)
    horizon_tried: int = 0
    cells_in_smt: int = 0
    time_s: float = 0.0

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")
        object.__setattr__(self, "status", OutcomeStatus(self.status))


# ---------------------------------------------------------------------------------------------
# pure helpers


def reach_distances(problem: Problem, robot: str) -> dict[int, int]:
    """BFS distance (steps) from the robot's start cells through its allowed cells."""
    allowed = set(problem.cells[robot])
    dist: dict[int, int] = {}
    queue: deque[int] = deque()
    for s in problem.starts(robot):
        if s in allowed and s not in dist:
            dist[s] = 0
            queue.append(s)
    while queue:
        c = queue.popleft()
        d = dist[c]
        if d >= problem.horizon:
            continue
        for n in problem.neighbors(c):
            if n in allowed and n not in dist:
                dist[n] = d + 1
                queue.append(n)
    return dist


@functools.lru_cache(maxsize=64)
def literals(f: Formula) -> tuple[Literal, ...]:
    """The NNF literals of ``f`` in a stable order (first occurrence); cached per formula
    (formulas are immutable and hash structurally).
    """
    out: list[Literal] = []
    seen: set[Literal] = set()

    def visit(g: Formula) -> None:
        if isinstance(g, Atom):
            lit = (g, True)
        elif isinstance(g, Not):
            if not isinstance(g.arg, Atom):
                raise ValueError(f"formula is not in NNF: {g}")
            lit = (g.arg, False)
        else:
            for c in g.children():
                visit(c)
            return
        if lit not in seen:
            seen.add(lit)
            out.append(lit)

    visit(f)
    return tuple(out)


def state_positions(steps: Sequence[Mapping[str, int]], robots: Sequence[str], state: State):
    """Cells of every robot in a state: robots[:j] at step k+1, the rest at step k."""
    k, j = state
    return {r: steps[k + 1][r] if i < j else steps[k][r] for i, r in enumerate(robots)}


def cross_states(problem: Problem, atom: Atom) -> list[int]:
    """The j (0 < j < n) whose intermediate state mixes old and new cells of the atom's robots."""
    rs = problem.atom_robots(atom)
    if len(rs) < 2:
        return []
    i1, i2 = sorted(problem.robots.index(r) for r in rs)
    return list(range(i1 + 1, i2 + 1))


def state_source(problem: Problem, atom: Atom, j: int) -> int | None:
    """Where an atom's value comes from in intermediate state j: 0 = step k, 1 = step k+1,
    None = a genuinely mixed state (only for atoms over two robots).
    """
    idx = [problem.robots.index(r) for r in problem.atom_robots(atom)]
    moved = [i < j for i in idx]
    if all(moved):
        return 1
    if not any(moved):
        return 0
    return None


def literal_truth(value: Value, positive: bool) -> bool:
    """Three-valued atom value -> literal truth (positive needs True, negative needs False)."""
    return value is True if positive else value is False
