"""What ``parkrangers bench`` runs: the paper's Table 1, the scene groups, the pipelines and
the ablation (the fast pipeline with exactly one ingredient switched back).
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.solve import Ingredients
from scenes import SURVEY, WILDLIFE, shipped

# The paper's Table 1 (24-thread Ryzen 9, CGAL + Z3, 14 labelling threads); plans of 10 steps.
PAPER_TABLE_1 = {
    "industrial-survey": {
        "nodes_processed": 703,
        "nodes_in_smt": 617,
        "planning_s": 14141.86,
        "total_s": 21574.83,
        "plan_steps": 10,
    },
    "wildlife-count": {
        "nodes_processed": 253,
        "nodes_in_smt": 223,
        "planning_s": 62.23,
        "total_s": 2512.91,
        "plan_steps": 10,
    },
}
DEFAULT_SCENES = (str(shipped(WILDLIFE)), str(shipped(SURVEY)))  # package data: any directory
# the paper-grade variants (scenes/README.md); ``bench`` without --scenes runs both groups
HARD_SCENES = (
    str(shipped("wildlife_count_hard.toml")),
    str(shipped("industrial_survey_hard.toml")),
)
# ``--refine``: scenes that only refinement solves (a gap and a slot narrower than any coarse
# cell, three drones meeting through doors, two drones keeping line of sight in a city)
REFINE_SCENES = tuple(
    str(shipped(f"refine/{n}.toml"))
    for n in ("gap_2d", "slot_3d", "meet_three_3d", "city_buddies_3d")
)
PAPER_N = 10  # the paper's fixed plan length


@dataclass(frozen=True, slots=True, kw_only=True)
class Pipeline:
    """One configuration: label method, encoding, loop ingredients, fixed plan length."""

    method: str
    encoding: str
    ingredients: Ingredients = Ingredients()
    fixed_n: int | None = None  # None: the horizon grows (no spec.horizon bound)


PIPELINES = {
    "fast": Pipeline(method="fast", encoding="linear"),
    # the paper's procedure: its label tests, its encoding (Algorithm 2), its fixed N = 10, and
    # every label in full; refinement from the root as in the paper (Algorithm 3)
    "paper": Pipeline(method="paper", encoding="paper", fixed_n=PAPER_N),
}


def _without(**switch: bool) -> Pipeline:
    """The fast pipeline with the named ingredients of ``Ingredients`` switched."""
    return Pipeline(method="fast", encoding="linear", ingredients=Ingredients(**switch))


# ``--ablation``: the fast pipeline with exactly one ingredient switched back
ABLATION = {
    "fast / paper labels": Pipeline(method="paper", encoding="linear"),
    "fast / paper encoding": Pipeline(method="fast", encoding="paper"),
    "fast / no hull-only pass": _without(hull_first=False),
    "fast / eager MIXED cells": _without(lazy_mixed=False),
    "fast / first optimistic plan": _without(fewest_open=False),
    "fast / no pruning": _without(prune=False),
    "fast / Z3 for the linear encoding": _without(sat_solver=False),
    "fast / shortest guide only": _without(guide_longer=False),
    "fast / no widening": _without(widen=False),
    "fast / fixed N = 10": Pipeline(method="fast", encoding="linear", fixed_n=PAPER_N),
}
