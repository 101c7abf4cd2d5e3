"""The golden corpus (``tests/golden``): scenes with known answers, solved without a deadline.

A golden solve is bounded by work (the scenes' ``max_depth`` and horizon), never by the wall
clock: a loaded CI machine must not turn a known answer into ``budget_exhausted``.
"""

from __future__ import annotations

import tomllib
from functools import cache

from planner.plan import PlanResult
from planner.scene import load_scene
from planner.solve import solve_scene
from tests.paths import GOLDEN

ANSWERS = tomllib.loads((GOLDEN / "answers.toml").read_text())
NO_DEADLINE_S = 1e6  # s: replaces the scenes' time_limit_s (11 days: work bounds the solve)


@cache
def solved(name: str, encoding: str = "linear") -> PlanResult:
    """The plan of golden scene ``name`` (cached per encoding), one worker, no deadline."""
    return solve_scene(
        load_scene(GOLDEN / f"{name}.toml"),
        encoding=encoding,
        workers=1,
        time_limit_s=NO_DEADLINE_S,
    )
