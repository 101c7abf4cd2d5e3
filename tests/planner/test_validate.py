"""Independent validation: valid plans pass, mutated plans are rejected with a reason; CLI codes."""

from __future__ import annotations

import copy
import json

import pytest

from execution.cli import main
from planner.core.geometry import Box
from planner.scene import load_scene
from planner.validate import validate_plan
from tests.paths import GOLDEN
from tests.planner.golden import solved

HIDE = GOLDEN / "g01_hide_and_see_2d.toml"
BUDDIES = GOLDEN / "g08_buddies_2d.toml"


@pytest.fixture(scope="module")
def hide():
    return load_scene(HIDE), solved(HIDE.stem).to_json()


@pytest.fixture(scope="module")
def buddies():
    return load_scene(BUDDIES), solved(BUDDIES.stem).to_json()


def _box(b: Box) -> dict:
    return b.to_json()


def test_valid_plan_passes(hide, buddies):
    for scene, doc in (hide, buddies):
        assert doc["status"] == "found"
        assert validate_plan(scene, doc) == []


def test_cell_swapped(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    k = len(bad["cells"]) // 2
    bad["cells"][k]["x"] = _box(Box.of([12, 8], [14, 10]))  # free, far away, right of the wall
    reasons = validate_plan(scene, bad)
    assert any("face-adjacent" in r for r in reasons), reasons


def test_cell_not_free(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    bad["cells"][1]["x"] = _box(Box.of([4, 4], [8, 8]))  # touches the wall at x = 7.5
    assert any("not free" in r for r in validate_plan(scene, bad))


def test_step_dropped(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    del bad["cells"][1]
    reasons = validate_plan(scene, bad)
    assert reasons and "horizon+1" in reasons[0]
    bad["horizon"] -= 1
    bad["waypoints"] = {"x": doc["waypoints"]["x"][:1] + doc["waypoints"]["x"][3:]}
    bad["certificate"] = [dict(e) for e in doc["certificate"] if e["step"] != 1]
    for e in bad["certificate"]:
        e["step"] -= e["step"] > 1
    reasons = validate_plan(scene, bad)
    assert any("face-adjacent" in r for r in reasons), reasons


def test_certificate_status_flipped(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    i = next(i for i, e in enumerate(bad["certificate"]) if e["status"] == "OCCLUDED")
    bad["certificate"][i]["status"] = "FULL"
    reasons = validate_plan(scene, bad)
    assert any(f"certificate[{i}]" in r and "re-verify" in r for r in reasons), reasons


def test_certificate_entry_missing_breaks_the_formula(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    c0 = doc["cells"][0]["x"]
    bad["certificate"] = [
        e for e in bad["certificate"] if not (e["cell"] == c0 and e["target"] == "R")
    ]
    assert any("formula" in r for r in validate_plan(scene, bad))


def test_certificate_attached_to_the_wrong_cell(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    bad["certificate"][0]["step"] = len(doc["cells"]) - 1
    assert any("cell is not" in r for r in validate_plan(scene, bad))


def test_start_moved(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    bad["waypoints"]["x"][0] = [3.0, 3.5]
    assert any("not the start" in r for r in validate_plan(scene, bad))
    moved = scene.__class__(
        **{
            **{f: getattr(scene, f) for f in scene.__dataclass_fields__},
            "robots": (scene.robots[0].__class__(name="x", start=(6.0, 2.0), radius=0.1),),
        }
    )
    reasons = validate_plan(moved, doc)
    assert any("does not contain the start" in r for r in reasons), reasons


def test_waypoint_outside_its_cell(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    bad["waypoints"]["x"][2] = [15.0, 15.0]
    assert any("waypoints.x[2]" in r for r in validate_plan(scene, bad))


def test_formula_and_robots_must_match(hide):
    scene, doc = hide
    bad = copy.deepcopy(doc)
    bad["formula"] = "F visible(x,G)"
    assert any(r.startswith("formula") for r in validate_plan(scene, bad))
    bad = copy.deepcopy(doc)
    bad["robots"] = ["y"]
    assert validate_plan(scene, bad)


def test_simultaneous_moves_need_a_certified_mixed_state(buddies):
    """G visible(x, y): a step that moves both robots is only valid if the state in between
    (x moved, y not yet) is certified FULL too; without those entries the plan is rejected."""
    scene, doc = buddies
    cells = doc["cells"]
    both = [k for k in range(doc["horizon"]) if all(cells[k][r] != cells[k + 1][r] for r in "xy")]
    assert both, "the plan should move both robots in some step"
    bad = copy.deepcopy(doc)
    bad["certificate"] = [e for e in doc["certificate"] if not e.get("moved")]
    reasons = validate_plan(scene, bad)
    assert any("one at a time" in r for r in reasons), reasons


def test_robots_may_not_share_cells(buddies):
    scene, doc = buddies
    bad = copy.deepcopy(doc)
    bad["cells"][-1]["y"] = bad["cells"][-1]["x"]
    assert any("share a cell" in r for r in validate_plan(scene, bad))


# ---------------------------------------------------------------------------------------------
# command line


def test_cli_plan_and_check(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", str(HIDE), "--out", str(out), "--workers", "1"]) == 0
    err = capsys.readouterr().err
    lines = err.splitlines()  # not a terminal: one line as planning starts, one as it ends
    assert lines[0].startswith("planning ") and lines[-1].startswith("plan: found")
    assert not [ln for ln in lines if ln.startswith("round ")]
    assert main(["check", str(HIDE), str(out)]) == 0
    assert capsys.readouterr().out.startswith("valid")
    doc = json.loads(out.read_text())
    doc["certificate"][0]["status"] = (
        "FULL" if doc["certificate"][0]["status"] != "FULL" else "OCCLUDED"
    )
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(doc))
    assert main(["check", str(HIDE), str(bad)]) == 1
    printed = capsys.readouterr().out
    assert printed.startswith("invalid") and "certificate[0]" in printed


def test_cli_check_bad_input(tmp_path, capsys):
    broken = tmp_path / "broken.json"
    broken.write_text("{ not json")
    assert main(["check", str(HIDE), str(broken)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("parkrangers: error:") and "JSON" in err[0]
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps({"format": "something-else/1"}))
    assert main(["check", str(HIDE), str(wrong)]) == 2
    assert "format" in capsys.readouterr().err
    assert main(["check", str(HIDE), str(tmp_path / "missing.json")]) == 2
    binary = tmp_path / "binary.json"
    binary.write_bytes(b"\xff\xfe\x00plan")
    capsys.readouterr()
    assert main(["check", str(HIDE), str(binary)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "binary.json" in err[0] and "UTF-8" in err[0]


def test_cli_infeasible_writes_status(tmp_path, capsys):
    out = tmp_path / "none.json"
    scene = GOLDEN / "g03_reach_too_far_2d.toml"
    assert main(["plan", str(scene), "--out", str(out), "--encoding", "paper"]) == 1
    doc = json.loads(out.read_text())
    assert (
        doc["status"] == "infeasible"
        and doc["cells"] == []
        and doc["format"] == "parkrangers-plan/1"
    )
    assert "infeasible" in capsys.readouterr().err
    assert main(["check", str(scene), str(out)]) == 1


def test_cli_plan_rejects_bad_options(tmp_path, capsys):
    assert main(["plan", str(HIDE), "--time-limit", "0"]) == 2
    assert main(["plan", str(tmp_path / "nope.toml")]) == 2
    assert not list(tmp_path.iterdir())
