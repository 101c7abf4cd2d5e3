"""The refinement loop on the golden corpus: statuses, shortest plans, validation, both encodings."""

from __future__ import annotations

import pytest

from planner.plan import STAT_KEYS, PlanResult, PlanStats, PlanStatus
from planner.scene import load_scene
from planner.solve import solve_scene
from planner.validate import validate_plan
from tests.paths import GOLDEN
from tests.planner.golden import ANSWERS, NO_DEADLINE_S, solved


def _cases(encoding: str):
    for name, ans in sorted(ANSWERS.items()):
        if encoding == "paper" and ans.get("linear_only"):
            continue  # the paper encoding exceeds the scene's time limit (answers.toml)
        slow = ans.get("slow") or (encoding == "paper" and ans.get("slow_paper"))
        marks = [pytest.mark.slow] if slow else []
        yield pytest.param(name, id=name, marks=marks)


def test_corpus_is_complete():
    scenes = {p.stem for p in GOLDEN.glob("*.toml")} - {"answers"}
    assert scenes == set(ANSWERS)
    assert len(scenes) >= 12
    dims = {load_scene(GOLDEN / f"{n}.toml").dimensions for n in scenes}
    robots = {len(load_scene(GOLDEN / f"{n}.toml").robots) for n in scenes}
    assert dims == {2, 3} and robots >= {1, 2, 3}
    assert {a["status"] for a in ANSWERS.values()} == {"found", "infeasible"}


def _check(name: str, encoding: str) -> PlanResult:
    ans = ANSWERS[name]
    res = solved(name, encoding)
    assert res.status is PlanStatus(ans["status"]), (name, encoding, res.reason)
    st = res.stats
    assert isinstance(st, PlanStats) and st.encoding == encoding and st.rounds is not None
    assert set(STAT_KEYS) <= set(res.to_json()["stats"])
    if res.found:
        assert 1 <= res.horizon <= load_scene(GOLDEN / f"{name}.toml").spec.horizon_bound
        if "steps" in ans:
            assert res.horizon == ans["steps"]
        assert validate_plan(load_scene(GOLDEN / f"{name}.toml"), res.to_json()) == []
        assert st.rounds >= ans.get("min_rounds", 1)
    else:
        doc = res.to_json()
        assert doc["cells"] == [] and doc["waypoints"] == {} and doc["certificate"] == []
    return res


@pytest.mark.parametrize("name", list(_cases("linear")))
def test_golden_linear(name):
    _check(name, "linear")


@pytest.mark.parametrize("name", list(_cases("paper")))
def test_golden_paper_agrees_with_linear(name):
    paper = _check(name, "paper")
    linear = solved(name, "linear")
    assert paper.status == linear.status
    assert paper.stats is not None and linear.stats is not None
    if paper.found and linear.stats.refinements == paper.stats.refinements == 0:
        assert paper.horizon == linear.horizon  # same lattice: both shortest


def test_refinement_rounds_lead_to_a_plan():
    res = solved("g13_peek_refine_2d", "linear")
    st = res.stats
    assert res.found and st is not None and st.rounds is not None
    assert st.rounds >= 3 and st.refinements >= 2
    # the coarse lattice alone has no plan within the horizon: the rounds were needed
    assert st.nodes_processed > st.nodes_in_smt


def test_budget_exhausted_on_a_tiny_time_limit():
    scene = load_scene(GOLDEN / "g13_peek_refine_2d.toml")
    res = solve_scene(scene, workers=1, time_limit_s=1e-3)
    assert res.status is PlanStatus.BUDGET_EXHAUSTED
    assert res.to_json()["cells"] == []


def test_progress_lines_per_round():
    lines: list[str] = []
    solve_scene(
        load_scene(GOLDEN / "g13_peek_refine_2d.toml"),
        workers=1,
        time_limit_s=NO_DEADLINE_S,
        progress=lines.append,
    )
    assert lines and all(
        ln.startswith("round ") and "cells" in ln and "labels" in ln and "optimistic" in ln
        for ln in lines
    )
    assert lines[-1].endswith(", found")


def test_plan_file_round_trip_and_waypoints():
    res = solved("g08_buddies_2d", "linear")
    doc = res.to_json()
    again = PlanResult.from_json(doc)
    assert again.to_json() == doc
    assert len(doc["cells"]) == doc["horizon"] + 1
    for r in doc["robots"]:
        assert len(doc["waypoints"][r]) == 2 * doc["horizon"] + 1


def test_two_robots_move_one_at_a_time_safely():
    """G visible(x, y): whenever both robots move in one step, the mixed state is certified."""
    res = solved("g08_buddies_2d", "linear")
    doc = res.to_json()
    both = [
        k
        for k in range(doc["horizon"])
        if all(doc["cells"][k][r] != doc["cells"][k + 1][r] for r in ("x", "y"))
    ]
    for k in both:
        mids = [e for e in doc["certificate"] if e["step"] == k and e.get("moved") == 1]
        assert mids and all(e["status"] == "FULL" for e in mids)
