"""``parkrangers run``: exit codes, output files, summary, bad input, the paper scenes (slow)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from execution.cli import main
from execution.report import check_report
from execution.trajectory import excursion
from planner.core.geometry import Box
from tests.paths import EXECUTION_DATA as DATA
from tests.paths import HANG_S, REPO

SCENE = str(DATA / "wall_one.toml")
PLAN = str(DATA / "wall_one.plan.json")


def _outs(tmp: Path) -> list[str]:
    return [
        "--record",
        str(tmp / "r.rrd"),
        "--report",
        str(tmp / "r.json"),
        "--plot",
        str(tmp / "r.png"),
    ]


def test_run_with_a_plan_file_writes_three_files(tmp_path, capsys):
    rc = main(["run", SCENE, "--plan", PLAN, *_outs(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "verdict: SATISFIED" in out and "plan steps: 4/4" in out
    assert str(tmp_path / "r.rrd") in out and "rerun " in out
    rep = json.loads((tmp_path / "r.json").read_text())
    assert check_report(rep) == [] and rep["verdict"] == "SATISFIED"
    png = (tmp_path / "r.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    assert (tmp_path / "r.rrd").stat().st_size > 10_000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.json", "r.png", "r.rrd"]  # no temps
    assert (tmp_path / "r.json").stat().st_mode & 0o044  # readable like any output file


def test_push_into_view_exits_1_and_names_the_atom(tmp_path, capsys):
    rc = main(["run", SCENE, "--plan", PLAN, "--push", "150:0,0,7", *_outs(tmp_path)])
    out = capsys.readouterr().out
    assert rc == 1
    assert "verdict: VIOLATED" in out and "tick 150" in out and "visible(x,R)" in out
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["violation_tick"] == 150 and rep["violation_atom"] == "visible(x,R)"
    assert rep["faults"]["push"] == [{"tick": 150, "delta": [0.0, 0.0, 7.0], "robots": []}]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--push", "150:0,7"], "--push: "),
        (["--push", "oops"], "--push: "),
        (["--push", "9:1,1,1@nobody"], "unknown robot"),
        (["--wind", "-1"], "--wind: "),
        (["--plot", "x.jpg"], "--plot: "),
    ],
)
def test_bad_options_exit_2_without_outputs(tmp_path, capsys, args, needle):
    outs = _outs(tmp_path)
    if "--plot" in args:
        outs = outs[:4]
    rc = main(["run", SCENE, "--plan", PLAN, *outs, *args])
    err = capsys.readouterr().err
    assert rc == 2
    line = [ln for ln in err.splitlines() if ln.startswith("parkrangers: error:")]
    assert len(line) == 1 and needle in line[0] and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []


def test_malformed_plan_file_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "parkrangers-plan/1", "cells": ')
    out = tmp_path / "out"
    out.mkdir()
    rc = main(["run", SCENE, "--plan", str(bad), *_outs(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "parkrangers: error:" in err and str(bad) in err
    assert list(out.iterdir()) == []


def test_invalid_plan_exits_1_with_reasons(tmp_path, capsys):
    plan = json.loads(Path(PLAN).read_text())
    # a last cell that does not see G: the plan no longer proves F visible(x, G)
    plan["certificate"][-1]["status"] = "OCCLUDED"
    path = tmp_path / "flipped.json"
    path.write_text(json.dumps(plan))
    out = tmp_path / "out"
    out.mkdir()
    rc = main(["run", SCENE, "--plan", str(path), *_outs(out)])
    err = capsys.readouterr().err
    assert rc == 1 and "invalid plan" in err
    assert len([ln for ln in err.splitlines() if ln.startswith("  ")]) >= 1
    assert list(out.iterdir()) == []


def test_default_outputs_under_recordings(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", SCENE, "--plan", PLAN, "--seed", "4"]) == 0
    names = sorted(p.name for p in (tmp_path / "recordings").iterdir())
    assert names == ["wall-one.png", "wall-one.report.json", "wall-one.rrd"]
    rep = json.loads((tmp_path / "recordings" / "wall-one.report.json").read_text())
    assert rep["seed"] == 4


def _inside_planned_cells(rep: dict, plan: dict) -> float:
    """Largest distance of any drone from its cells of steps k and k+1 (independent check)."""
    worst, last = 0.0, len(plan["cells"]) - 1
    for r, pts in rep["trajectory"].items():
        for p, k in zip(pts, rep["plan_step"]):
            ks = [k] + ([k + 1] if k < last else [])
            cells = [Box.of(plan["cells"][j][r]["min"], plan["cells"][j][r]["max"]) for j in ks]
            worst = max(worst, excursion(cells, p))
    return worst


@pytest.mark.slow
def test_run_plans_when_no_plan_is_given(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["run", SCENE]) == 0
    rec = tmp_path / "recordings"
    plan = json.loads((rec / "wall-one.plan.json").read_text())
    rep = json.loads((rec / "wall-one.report.json").read_text())
    assert plan["status"] == "found" and rep["verdict"] == "SATISFIED"
    assert _inside_planned_cells(rep, plan) <= rep["max_cell_excursion_m"] + 1e-6


def _run_cli(tmp: Path, scene: Path, *extra: str) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "RERUN"}
    return subprocess.run(
        [sys.executable, "-m", "execution", "run", str(scene), *_outs(tmp), *extra],
        capture_output=True,
        text=True,
        cwd=tmp,
        env=env,
        timeout=HANG_S,
    )


def _paper_run(tmp: Path, name: str) -> tuple[dict, dict, str]:
    scene = REPO / "scenes" / f"{name}.toml"
    if not scene.exists():
        pytest.skip(f"{scene} not written yet")
    proc = _run_cli(tmp, scene)
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    rep = json.loads((tmp / "r.json").read_text())
    plan = json.loads((tmp / f"{rep['scene']}.plan.json").read_text())
    print(f"{name}: sim {rep['sim_time_s']:.1f} s, excursion {rep['max_cell_excursion_m']:.3f} m")
    return rep, plan, proc.stdout


@pytest.fixture(scope="module")
def wildlife(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wildlife")
    return (tmp, *_paper_run(tmp, "wildlife_count"))


def _satisfied(rep: dict, plan: dict, out: str) -> None:
    assert "verdict: SATISFIED" in out
    assert rep["verdict"] == "SATISFIED" and rep["collisions"] == [] and check_report(rep) == []
    assert rep["steps_reached"] == rep["plan_steps"] == len(plan["cells"]) - 1
    assert _inside_planned_cells(rep, plan) <= rep["max_cell_excursion_m"] + 1e-6
    assert rep["max_cell_excursion_m"] < 0.25


@pytest.mark.slow
def test_wildlife_count_ends_satisfied(wildlife):
    _, rep, plan, out = wildlife
    _satisfied(rep, plan, out)


@pytest.mark.slow
def test_industrial_survey_ends_satisfied(tmp_path):
    _satisfied(*_paper_run(tmp_path, "industrial_survey"))


@pytest.mark.slow
def test_wildlife_push_into_the_saddle_view_is_violated(wildlife, tmp_path):
    tmp, _, _, _ = wildlife
    scene = REPO / "scenes" / "wildlife_count.toml"
    plan = tmp / "wildlife-count.plan.json"
    # 46 m north puts the drone beyond the ridge's saddle, in R's line of sight
    proc = _run_cli(tmp_path, scene, "--plan", str(plan), "--push", "300:0,46,0")
    assert proc.returncode == 1, proc.stdout + proc.stderr[-3000:]
    assert "violation: tick 300" in proc.stdout and "visible(x,R)" in proc.stdout
    rep = json.loads((tmp_path / "r.json").read_text())
    assert rep["violation_tick"] == 300 and rep["violation_atom"] == "visible(x,R)"
    assert rep["atoms"]["visible(x,R)"][299] is False


@pytest.mark.slow
def test_make_demo_writes_the_outputs_with_bounded_work(tmp_path):
    if not (REPO / "scenes" / "wildlife_count.toml").exists() or shutil.which("make") is None:
        pytest.skip("no wildlife scene or no make")
    work = tmp_path / "clone"
    shutil.copytree(
        REPO,
        work,
        ignore=shutil.ignore_patterns(
            ".git", "recordings", "__pycache__", ".venv", "*.egg-info", ".*cache"
        ),
    )
    (work / ".venv").symlink_to(REPO / ".venv")
    stamp = tmp_path / "installed"  # newer than pyproject.toml: make installs nothing
    stamp.touch()
    env = {k: v for k, v in os.environ.items() if k != "RERUN"}
    proc = subprocess.run(
        ["make", "demo", f"STAMP={stamp}"],
        cwd=work,
        capture_output=True,
        text=True,
        env=env,
        timeout=HANG_S,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    for f in ("wildlife-count.rrd", "wildlife-count.report.json", "wildlife-count.png"):
        assert (work / "recordings" / f).stat().st_size > 0
    assert "verdict: SATISFIED" in proc.stdout
    rep = json.loads((work / "recordings" / "wildlife-count.report.json").read_text())
    assert np.isfinite(rep["sim_time_s"])
    # the demo's cost in work units, not seconds (measured from the root: 41-97 nodes, 5-12
    # refinements, under 30 rounds; a 3-step flight of a few hundred ticks at 48 Hz)
    stats = json.loads((work / "recordings" / "wildlife-count.plan.json").read_text())["stats"]
    assert stats["nodes_processed"] <= 2_000 and stats["label_tests"] <= 60_000, stats
    assert stats["refinements"] >= 1 and stats["rounds"] <= 60, stats  # refined from the root
    assert len(rep["ticks"]) <= 60 * rep["control_hz"], len(rep["ticks"])
