"""Typed plan results: PlanStatus, PlanStats and the plan file they write (parkrangers-plan/1).

The files in ``tests/data/plans`` were written by ``parkrangers plan`` before the results were
typed (``"status"`` and ``"stats"`` were plain dicts then): reading and writing them back must
give the same bytes, and a fresh solve must write the same fields with the same JSON types.
"""

from __future__ import annotations

import json

import pytest

from planner.core.errors import PlanFileError
from planner.plan import PLAN_STATUSES, STAT_KEYS, PlanResult, PlanStats, PlanStatus
from tests.paths import DATA
from tests.planner.golden import solved

PLANS = DATA / "plans"
TOP_KEYS = ["format", "scene", "status", "formula", "horizon", "robots", "cells", "waypoints",
            "certificate", "stats"]  # fmt: skip
LOOP_KEYS = ["rounds", "labels", "labels_computed", "labels_inherited",
             "labels_computed_per_round"]  # fmt: skip


def _text(doc: dict) -> str:
    return json.dumps(doc, indent=2) + "\n"  # as execution.cliutil.write_json writes it


def _types(obj):
    """The JSON types of a document, keys in order (lists by their first element)."""
    if isinstance(obj, dict):
        return [(k, _types(v)) for k, v in obj.items()]
    if isinstance(obj, list):
        return [_types(obj[0])] if obj else []
    return type(obj).__name__


@pytest.mark.parametrize("name", ["g02_reach_2d", "g03_reach_too_far_2d"])
def test_files_written_before_the_types_read_and_write_back_byte_identical(name):
    text = (PLANS / f"{name}.plan.json").read_text()
    plan = PlanResult.from_json(json.loads(text))
    assert isinstance(plan.status, PlanStatus) and isinstance(plan.stats, PlanStats)
    assert _text(plan.to_json()) == text


@pytest.mark.parametrize("name", ["g02_reach_2d", "g03_reach_too_far_2d"])
def test_a_fresh_solve_writes_the_same_fields_and_types(name):
    old = json.loads((PLANS / f"{name}.plan.json").read_text())
    doc = solved(name).to_json()
    assert _types(doc) == _types(old)
    assert list(doc)[: len(TOP_KEYS)] == TOP_KEYS
    assert list(doc["stats"]) == [*STAT_KEYS, *LOOP_KEYS]
    assert type(doc["status"]) is str and doc["status"] == old["status"]
    # the status is written as its value: the text has no trace of the enum
    assert f'"status": "{old["status"]}"' in _text(doc)


def test_status_enum_values_are_the_file_strings():
    assert PLAN_STATUSES == ("found", "infeasible", "budget_exhausted")
    assert [PlanStatus(s).value for s in PLAN_STATUSES] == list(PLAN_STATUSES)
    assert json.dumps(PlanStatus.BUDGET_EXHAUSTED) == '"budget_exhausted"'
    res = PlanResult(status="infeasible", scene="s", formula="F in(x,G)", robots=("x",), horizon=3)
    assert res.status is PlanStatus.INFEASIBLE and not res.found
    with pytest.raises(ValueError, match="status must be one of"):
        PlanResult(status="lost", scene="s", formula="true", robots=("x",), horizon=1)


def test_stats_round_trip_and_optional_keys():
    st = solved("g02_reach_2d").stats
    assert st is not None and st.rounds is not None and st.rounds >= 1
    assert PlanStats.from_json(json.loads(json.dumps(st.to_json()))) == st
    core = {k: v for k, v in st.to_json().items() if k in STAT_KEYS}
    again = PlanStats.from_json(core)
    assert again.rounds is None and list(again.to_json()) == list(STAT_KEYS)
    # keys a later version may add are ignored when read
    assert PlanStats.from_json({**core, "new_counter": 3}) == again


def test_stats_errors_name_the_field():
    doc = json.loads((PLANS / "g03_reach_too_far_2d.plan.json").read_text())
    bad = dict(doc, stats={k: v for k, v in doc["stats"].items() if k != "total_s"})
    with pytest.raises(PlanFileError, match="stats.total_s: missing"):
        PlanResult.from_json(bad)
    for key, value in (("nodes_processed", 1.5), ("label_tests", True), ("method", 3)):
        bad = dict(doc, stats={**doc["stats"], key: value})
        with pytest.raises(PlanFileError, match=f"stats.{key}: expected"):
            PlanResult.from_json(bad)
    # a file without stats (hand-written plans) still parses; it writes {} back
    empty = PlanResult.from_json(dict(doc, stats={}))
    assert empty.stats is None and empty.to_json()["stats"] == {}
