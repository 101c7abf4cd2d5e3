"""Progress on stderr: one line per stage off a terminal, a live display ending in a line on one."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from execution.progress import Progress
from tests.paths import DATA, HANG_S

EXE = Path(sys.executable).with_name("parkrangers")


def test_off_a_terminal_each_stage_is_one_start_line_and_one_final_line(tmp_path):
    scene = DATA / "scenes" / "box_wall_3d.toml"
    r = subprocess.run(
        [str(EXE), "plan", str(scene), "--out", "p.json", "--workers", "1"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )
    assert r.returncode == 0, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 2, lines  # the refinement rounds are not logged line by line
    assert lines[0] == "planning box-wall-3d ..." and lines[1].startswith("plan: found, ")


def test_live_display_ends_with_the_final_line(capsys):
    with Progress(live=True) as prog:
        prog.stage("flying")
        for t in range(5):
            prog.update(f"{t} / 4 s sim", completed=t, total=4)
        prog.done("flown: SATISFIED")
        prog.stage("recording")  # a second stage, left open: closed by the with block
        prog.update("half")
    err = capsys.readouterr().err
    assert err.splitlines().count("flown: SATISFIED") == 1  # the stage's final line, once


def test_quiet_progress_prints_only_stage_and_final_lines(capsys):
    prog = Progress(live=False)
    prog.stage("labelling 3 pairs")
    prog.update("pair 1")
    prog.update("pair 2")
    prog.done("labelled 3 pairs")
    assert capsys.readouterr().err.splitlines() == ["labelling 3 pairs ...", "labelled 3 pairs"]
