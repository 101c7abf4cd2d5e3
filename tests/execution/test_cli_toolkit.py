"""The installed ``parkrangers`` as a user runs it: version, help, usage, outputs checked before
any work, ``--json``, error lines, BOMs, directories, plans of other scenes, ``--gui``.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from execution.cli import build_parser
from tests.paths import DATA as TEST_DATA
from tests.paths import EXECUTION_DATA as DATA
from tests.paths import HANG_S, REPO

EXE = Path(sys.executable).with_name("parkrangers")
WALL = DATA / "wall_one.toml"
WALL_PLAN = DATA / "wall_one.plan.json"
TINY = TEST_DATA / "scenes" / "box_wall_3d.toml"
PNG = b"\x89PNG\r\n\x1a\n"


def pr(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(EXE), *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=HANG_S,
        env=env,
    )


def one_error_line(r: subprocess.CompletedProcess) -> str:
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert lines and lines[0].startswith("parkrangers: error: "), r.stderr
    assert "Traceback" not in r.stderr
    assert len(lines) == 1, r.stderr  # not a terminal: no caret display either
    return lines[0]


def test_version_matches_the_package(tmp_path) -> None:
    r = pr("--version", cwd=tmp_path)
    meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]
    assert r.returncode == 0
    assert (
        r.stdout.strip()
        == f"parkrangers {meta}"
        == f"parkrangers {importlib.metadata.version('parkrangers')}"
    )


def test_bare_command_prints_usage_and_exits_2(tmp_path) -> None:
    r = pr(cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.startswith("usage: parkrangers") and "exit codes:" in r.stderr
    for command in ("validate", "plan", "label", "check", "run", "bench"):
        assert command in r.stderr


def test_help_gives_every_default_and_the_exit_codes(tmp_path) -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    for name, p in sub.choices.items():
        text = p.format_help()
        assert "exit codes:" in text and "  2  bad input" in text, name
        for action in p._actions:
            if action.dest == "help":
                continue
            assert action.help, (name, action.dest)  # positionals say what they are
            if action.option_strings and action.dest != "version":
                shown = p._get_formatter()._get_help_string(action)
                assert "default" in shown, (name, action.dest, shown)
    r = pr("run", "--help", cwd=tmp_path)
    assert r.returncode == 0 and "(default: 0)" in r.stdout and "exit codes:" in r.stdout


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (["plan", TINY, "--out", "{tmp}"], "--out: is a directory"),
        (["plan", TINY, "--out", "{tmp}/missing/p.json"], "--out: folder"),
        (["plan", TINY, "--out", "/sys/p.json"], "--out: cannot write here"),
        (["plan", TINY, "--plot", "{tmp}"], "--plot: must end in .png"),
        (["label", TINY, "--pairs", "{tmp}/pairs.json", "--out", "{tmp}"], "--out: is a directory"),
        (["run", WALL, "--plan", WALL_PLAN, "--record", "/sys/r.rrd"], "--record: cannot write"),
        (["run", WALL, "--plan", WALL_PLAN, "--report", "{tmp}"], "--report: is a directory"),
        (["run", WALL, "--record", "{tmp}/no/r.rrd"], "--record: folder"),
        (["bench", "--json", "{tmp}"], "--json: is a directory"),
        (["validate", TINY, "--plot", "/sys/v.png"], "--plot: cannot write"),
    ],
)
def test_unwritable_outputs_fail_before_any_work(tmp_path, args, what) -> None:
    (tmp_path / "pairs.json").write_text("[]")
    before = sorted(tmp_path.iterdir())
    r = pr(*[str(a).replace("{tmp}", str(tmp_path)) for a in args], cwd=tmp_path)
    line = one_error_line(r)
    assert what in line, line
    assert r.stdout == ""  # nothing was planned, labelled or flown: no summary
    assert sorted(tmp_path.iterdir()) == before  # and nothing written, not even a temp file


def test_a_failing_recording_leaves_no_report_behind(tmp_path, monkeypatch, capsys) -> None:
    from execution import cmd_run
    from execution.cli import main

    def broken(path, *a, **k):
        Path(path).write_bytes(b"half a recording")
        raise OSError(28, "No space left on device", str(path))

    monkeypatch.setattr(cmd_run, "record_run", broken)
    monkeypatch.setattr(cmd_run, "recording_enabled", lambda: True)
    outs = [
        "--record",
        tmp_path / "r.rrd",
        "--report",
        tmp_path / "r.json",
        "--plot",
        tmp_path / "r.png",
    ]
    rc = main(["run", str(WALL), "--plan", str(WALL_PLAN), *map(str, outs)])
    err = capsys.readouterr().err
    assert rc == 2 and "No space left on device" in err.splitlines()[-1]
    assert list(tmp_path.iterdir()) == []  # no report, no picture, no temporary files


def test_json_outputs_and_plan_out_path(tmp_path) -> None:
    r = pr("validate", TINY, "--json", cwd=tmp_path)
    doc = json.loads(r.stdout)
    assert r.returncode == 0 and doc["valid"] and doc["scene"] == "box-wall-3d"
    assert doc["robots"] == [{"name": "x", "start": [2.0, 2.0, 3.0], "radius": 0.1}]
    assert doc["obstacles"] == {"box": 2} and doc["horizon"] == 6

    r = pr("plan", TINY, "--out", "p.json", "--plot", "p.png", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "p.json"  # the path it wrote, nothing else
    assert json.loads((tmp_path / "p.json").read_text())["status"] == "found"
    assert (tmp_path / "p.png").read_bytes()[:8] == PNG

    r = pr("check", TINY, "p.json", "--json", cwd=tmp_path)
    assert r.returncode == 0 and json.loads(r.stdout) == {
        "valid": True,
        "scene": "box-wall-3d",
        "plan": "p.json",
        "reasons": [],
    }
    plan = json.loads((tmp_path / "p.json").read_text())
    plan["cells"][-1] = plan["cells"][0]  # never sees G any more
    (tmp_path / "bad.json").write_text(json.dumps(plan))
    r = pr("check", TINY, "bad.json", "--json", cwd=tmp_path)
    doc = json.loads(r.stdout)
    assert r.returncode == 1 and doc["valid"] is False and doc["reasons"]

    r = pr("validate", TINY, "--plot", "v.png", cwd=tmp_path)
    assert r.returncode == 0 and (tmp_path / "v.png").read_bytes()[:8] == PNG


def test_run_json(tmp_path) -> None:
    r = pr(
        "run",
        WALL,
        "--plan",
        WALL_PLAN,
        "--json",
        "--record",
        "r.rrd",
        "--report",
        "r.json",
        "--plot",
        "r.png",
        cwd=tmp_path,
    )
    doc = json.loads(r.stdout)
    rep = json.loads((tmp_path / "r.json").read_text())
    assert r.returncode == 0 and doc["verdict"] == rep["verdict"] == "SATISFIED"
    assert doc["exit_code"] == 0 and doc["collisions"] == [] and doc["scene"] == "wall-one"
    assert doc["files"]["report"] == "r.json" and doc["files"]["plan"] == str(WALL_PLAN)


def test_byte_order_marks_are_accepted(tmp_path) -> None:
    bom = b"\xef\xbb\xbf"
    (tmp_path / "s.toml").write_bytes(bom + WALL.read_bytes())
    (tmp_path / "p.json").write_bytes(bom + WALL_PLAN.read_bytes())
    (tmp_path / "pairs.json").write_bytes(
        bom
        + b'[{"a": {"min": [1, 1, 1], "max": [2, 2, 2]}, "b": {"min": [3, 3, 1], "max": [4, 4, 2]}}]'
    )
    assert pr("validate", "s.toml", cwd=tmp_path).returncode == 0
    r = pr("check", "s.toml", "p.json", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout.startswith("valid"), r.stderr
    r = pr("label", "s.toml", "--pairs", "pairs.json", "--workers", "1", cwd=tmp_path)
    assert r.returncode == 0 and json.loads(r.stdout)[0]["status"], r.stderr


@pytest.mark.parametrize(
    "args",
    [
        ["validate", "{tmp}"],
        ["check", WALL, "{tmp}"],
        ["label", WALL, "--pairs", "{tmp}"],
        ["run", WALL, "--plan", "{tmp}"],
    ],
)
def test_a_directory_where_a_file_is_expected_says_so(tmp_path, args) -> None:
    line = one_error_line(pr(*[str(a).replace("{tmp}", str(tmp_path)) for a in args], cwd=tmp_path))
    assert line == f"parkrangers: error: {tmp_path}: is a directory, expected a file"


@pytest.mark.parametrize("command", ["check", "run"])
def test_a_plan_for_another_scene_is_bad_input(tmp_path, command) -> None:
    r = (
        pr(command, DATA / "wall_two.toml", WALL_PLAN, cwd=tmp_path)
        if command == "check"
        else pr(
            "run", DATA / "wall_two.toml", "--plan", WALL_PLAN, "--report", "r.json", cwd=tmp_path
        )
    )
    line = one_error_line(r)
    assert f"{WALL_PLAN}: scene: the plan is for scene 'wall-one', not 'wall-two'" in line
    assert list(tmp_path.iterdir()) == []


def test_run_gui_without_a_display_exits_2(tmp_path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    r = pr("run", WALL, "--plan", WALL_PLAN, "--gui", cwd=tmp_path, env=env)
    assert "--gui: no display" in one_error_line(r)
    assert list(tmp_path.iterdir()) == []


def test_formula_errors_are_one_line_off_a_terminal(tmp_path) -> None:
    text = WALL.read_text().replace('formula = "', 'formula = "G (', 1)
    (tmp_path / "s.toml").write_text(text)
    line = one_error_line(pr("validate", "s.toml", cwd=tmp_path))
    assert line.startswith("parkrangers: error: s.toml: spec.formula: ") and "(column " in line
