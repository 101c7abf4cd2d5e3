"""``parkrangers label``: output format, atomic file, bad pairs files (one line, exit 2)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from tests.paths import HANG_S

SCENE = """version = 1
name = "wall"
[world]
dimensions = 3
bounds = [[0, 0, 0], [40, 40, 20]]
[spec]
formula = "F visible(x, G)"
horizon = 5
[[robots]]
name = "x"
start = [2, 2, 2]
[[regions]]
name = "G"
min = [30, 30, 0]
max = [34, 34, 4]
[[obstacles]]
type = "box"
min = [18, 0, 0]
max = [22, 40, 10]
"""

PAIRS = [
    {"a": {"min": [2, 2, 2], "max": [6, 6, 6]}, "b": {"min": [30, 30, 2], "max": [34, 34, 6]}},
    {"a": {"min": [2, 2, 2], "max": [6, 6, 6]}, "b": {"min": [30, 30, 2], "max": [34, 34, 16]}},
    {"a": {"min": [2, 2, 12], "max": [6, 6, 16]}, "b": {"min": [30, 30, 12], "max": [34, 34, 16]}},
]


def cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "execution", *args],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )


@pytest.fixture()
def files(tmp_path):
    (tmp_path / "s.toml").write_text(SCENE)
    (tmp_path / "p.json").write_text(json.dumps(PAIRS))
    return tmp_path


@pytest.mark.parametrize("method", ["fast", "paper"])
def test_label_writes_the_labels(files, method):
    (files / "out").mkdir()  # an output's folder must exist (a missing one is bad input)
    r = cli(
        "label",
        "s.toml",
        "--pairs",
        "p.json",
        "--out",
        "out/l.json",
        "--method",
        method,
        "--workers",
        "1",
        cwd=files,
    )
    assert r.returncode == 0, r.stderr
    assert r.stdout == ""
    out = json.loads((files / "out/l.json").read_text())
    assert [e["status"] for e in out] == ["OCCLUDED", "PARTIAL", "FULL"]
    assert [e["a"] for e in out] == [p["a"] for p in PAIRS]
    assert "free_segment" in out[1] and "blocked_segment" in out[1]
    assert "free_segment" not in out[0] and all(e["proof"] for e in out)
    assert not [p for p in (files / "out").iterdir() if p.name.startswith(".")]


def test_label_prints_to_stdout_with_two_workers(files):
    r = cli("label", "s.toml", "--pairs", "p.json", "--workers", "2", cwd=files)
    assert r.returncode == 0, r.stderr
    assert [e["status"] for e in json.loads(r.stdout)] == ["OCCLUDED", "PARTIAL", "FULL"]


@pytest.mark.parametrize(
    "content, where",
    [
        (PAIRS[:3] + [{"a": {"min": [2, 2], "max": [6, 6, 6]}, "b": PAIRS[0]["b"]}], "[3].a.min"),
        ([PAIRS[0], {"a": PAIRS[0]["a"]}], "[1].b"),
        ([{"a": {"min": [5, 5, 5], "max": [1, 1, 1]}, "b": PAIRS[0]["b"]}], "[0].a.min"),
        ([{"a": {"min": [0, 0, "x"], "max": [1, 1, 1]}, "b": PAIRS[0]["b"]}], "[0].a.min"),
        ({"a": 1}, "p.json: expected a list"),
        ("not json", "invalid JSON"),
    ],
)
def test_bad_pairs_file(files, content, where):
    out = files / "out.json"
    (files / "p.json").write_text(content if isinstance(content, str) else json.dumps(content))
    r = cli("label", "s.toml", "--pairs", "p.json", "--out", str(out), cwd=files)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("parkrangers: error: p.json"), r.stderr
    assert where in lines[0]
    assert "Traceback" not in r.stderr and r.stdout == "" and not out.exists()


def test_missing_pairs_file(files):
    r = cli("label", "s.toml", "--pairs", "nope.json", cwd=files)
    assert r.returncode == 2 and "nope.json" in r.stderr and len(r.stderr.splitlines()) == 1
