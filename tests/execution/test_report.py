"""Report helpers: schema check, blame of the violating atom, region roles, 2D flights."""

from __future__ import annotations

import dataclasses
import json

import pytest

from execution.analysis import blame, region_roles
from execution.faults import parse_push
from execution.report import FORMAT, RunDetails, RunReport, StopReason, check_report, dumps_report
from execution.rollout import rollout
from planner.core.geometry import Box
from planner.ltl import Verdict, evaluate, parse
from planner.scene import load_scene
from tests.paths import EXECUTION_DATA as DATA

# written by `parkrangers run` (tests/golden/g02_reach_2d.toml) before verdict and stop reason
# were typed: the typed report must read and write it back to the same bytes
BEFORE_TYPES = DATA / "g02_reach_2d.report.json"


def _report() -> RunReport:
    """The design example's fields only (no details)."""
    return RunReport(
        scene="s",
        formula="G !visible(x,R)",
        verdict="VIOLATED",
        violation_tick=1,
        collisions=[{"tick": 1, "robot": "x", "with": "obstacle 0"}],
        sim_time_s=0.02,
        wall_time_s=0.1,
        max_cell_excursion_m=0.0,
        ticks=[0.0, 0.02],
        trajectory={"x": [[0, 0, 0], [0, 0, 1]]},
        atoms={"visible(x,R)": [False, None]},
        plan_step=[0, 0],
    )


def _minimal() -> dict:
    """The design example's fields only (no details), as JSON."""
    return _report().to_json()


def _types(doc: dict) -> list[tuple[str, str]]:
    return [(k, type(v).__name__) for k, v in doc.items()]


def test_a_report_written_before_the_types_round_trips_byte_identical():
    text = BEFORE_TYPES.read_text()
    run = RunReport.from_json(json.loads(text))
    assert run.verdict is Verdict.SATISFIED and run.details is not None
    assert run.details.stop_reason is StopReason.COMPLETED
    assert dumps_report(run.to_json()) == text


def test_report_dataclass_round_trips_and_writes_plain_strings():
    run = _report()
    assert run.verdict is Verdict.VIOLATED  # a string is converted
    doc = json.loads(json.dumps(run.to_json()))
    assert RunReport.from_json(doc) == run
    assert type(run.to_json()["verdict"]) is str
    full = json.loads(BEFORE_TYPES.read_text())
    again = RunReport.from_json(full)
    assert isinstance(again.details, RunDetails) and again.to_json() == full
    assert type(again.to_json()["stop_reason"]) is str
    with pytest.raises(ValueError, match="verdict: must be one of"):
        RunReport.from_json({**full, "verdict": "OK"})
    with pytest.raises(ValueError):
        dataclasses.replace(run, verdict="OK")


def test_check_report_accepts_the_design_example_and_finds_defects():
    assert check_report(_minimal()) == []
    for mutate, field in [
        (lambda r: r.update(format="x"), "format"),
        (lambda r: r.update(verdict="OK"), "verdict"),
        (lambda r: r.update(violation_tick=None), "violation_tick"),
        (lambda r: r.update(violation_tick=5), "violation_tick"),
        (lambda r: r["trajectory"]["x"].pop(), "trajectory.x"),
        (lambda r: r["atoms"]["visible(x,R)"].__setitem__(0, 0.5), "atoms.visible(x,R)"),
        (lambda r: r.update(plan_step=[1, 0]), "plan_step"),
        (lambda r: r.update(ticks=[0.1, 0.0]), "ticks"),
        (lambda r: r.update(sim_time_s=-1), "sim_time_s"),
        (lambda r: r["collisions"].append({"tick": "a"}), "collisions[1]"),
    ]:
        rep = json.loads(json.dumps(_minimal()))
        mutate(rep)
        errs = check_report(rep)
        assert errs and any(e.startswith(field) for e in errs), (field, errs)


def test_report_json_starts_with_the_fixed_fields():
    doc = _minimal()
    assert list(doc)[:2] == ["format", "scene"] and doc["format"] == FORMAT
    assert list(doc)[-1] == "plan_step"  # no details: nothing after the fixed fields


def test_dumps_report_round_trips():
    rep = _minimal()
    text = dumps_report(rep)
    assert json.loads(text) == rep and len(text.splitlines()) == len(rep) + 2


def test_blame_names_the_atom_that_broke():
    f = parse("G !visible(x,R) & G (in(x,A) | visible(x,G))")
    ok = {"visible(x,R)": False, "in(x,A)": True, "visible(x,G)": None}
    trace = [ok, ok, {**ok, "visible(x,R)": None}]
    assert blame(f, trace, 2) == ["visible(x,R)"]
    trace = [ok, {**ok, "in(x,A)": False}]
    assert blame(f, trace, 1) == ["in(x,A)"]
    # violated only at the end of the trace: F never met; the last tick could have met it
    g = parse("G !visible(x,R) & F visible(x,G)")
    trace = [{"visible(x,R)": False, "visible(x,G)": None}] * 3  # g's atoms only
    assert not evaluate(g, trace)
    assert blame(g, trace, 2, final=True) == ["visible(x,G)"]


def test_region_roles_follow_literal_polarity():
    names = ["R", "G", "A", "B", "C"]
    roles = region_roles(parse("G !visible(x,R) & F visible(x,G)"), names)
    assert roles == {"R": "avoid", "G": "target", "A": "other", "B": "other", "C": "other"}
    roles = region_roles(parse("(visible(x,A) -> F in(x,B)) & (visible(x,C) <-> in(x,R))"), names)
    assert roles["A"] == "avoid" and roles["B"] == "target"
    assert roles["C"] == "mixed" and roles["R"] == "mixed"
    assert region_roles(parse("!(visible(x,A) | !visible(x,B))"), ["A", "B"]) == {
        "A": "avoid",
        "B": "target",
    }


def test_2d_flight_ends_inside_the_target_region():
    scene = load_scene(DATA / "flat_2d.toml")
    plan = json.loads((DATA / "flat_2d.plan.json").read_text())
    rep = rollout(scene, plan, seed=0).report
    assert check_report(rep) == [] and rep["verdict"] == "SATISFIED"
    # the same fields, in the same order and of the same JSON types, as before the types
    assert _types(rep) == _types(json.loads(BEFORE_TYPES.read_text()))
    assert all(len(p) == 2 for p in rep["trajectory"]["x"])  # scene dimensions
    g = scene.region("G").box
    end = rep["trajectory"]["x"][-1]
    assert g.contains_point(end) and rep["atoms"]["in(x,G)"][-1] is True
    assert rep["atoms"]["in(x,G)"][0] is False
    cmp_ = rep["plan_comparison"]
    assert "in(x,G)" in cmp_["relied_atoms"] and cmp_["all_held"]
    assert rep["max_cell_excursion_m"] < 0.1
    first_in = rep["atoms"]["in(x,G)"].index(True)
    assert rep["plan_step"][first_in] >= 2  # G is only entered on the last transition
    assert Box.of(*[plan["cells"][3]["x"][k] for k in ("min", "max")]) == g


def test_2d_push_syntax_and_violation():
    scene = load_scene(DATA / "flat_2d.toml")
    plan = json.loads((DATA / "flat_2d.plan.json").read_text())
    with pytest.raises(ValueError, match="2 components"):
        parse_push("10:1,1,1", dims=2, robots=["x"])
    # at tick 60 the drone is near (2, 3); 4 m east it is still west of the wall: still hidden
    rep = rollout(scene, plan, pushes=[parse_push("60:4,0", dims=2, robots=["x"])]).report
    assert rep["verdict"] == "SATISFIED" and rep["max_cell_excursion_m"] > 1.0
    assert rep["plan_comparison"]["all_held"]
