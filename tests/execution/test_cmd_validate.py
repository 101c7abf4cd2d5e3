"""``parkrangers validate``: summaries of good scenes, one-line errors for the malformed corpus."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from execution.cli import main
from planner.scene import HORIZON_CAP, load_scene
from tests.paths import HANG_S, REPO

BAD = REPO / "tests" / "data" / "bad_scenes"
PREFIX = "parkrangers: error: "

# (file in tests/data/bad_scenes, substring of the "<file>: <field>: <what>" part that must
# appear: the field path, plus a word of the reason where the field alone is ambiguous)
CORPUS = [
    ("toml_syntax.toml", "line 9: TOML syntax error"),
    ("unknown_key_top.toml", ": colour: unknown key"),
    ("unknown_key_obstacle.toml", ": obstacles[1].height: unknown key"),
    ("bool_as_number.toml", ": robots[0].radius: must be a number, got a boolean true"),
    ("string_as_number.toml", ": robots[0].start[0]: must be a number"),
    ("wrong_length.toml", ": robots[0].start: must have 3 coordinates"),
    ("nonfinite.toml", ": world.bounds[1][1]: must be finite, got inf"),
    (
        "min_ge_max.toml",
        ": obstacles[3].max: must exceed min [1, 1, 0] in every coordinate, got [1, 1, 0]",
    ),
    ("bounds_flat.toml", ": world.bounds[1]: must exceed min"),
    ("negative_radius.toml", ": robots[0].radius: must be >= 0, got -0.5"),
    ("duplicate_name.toml", ': regions[1].name: duplicate name "x"'),
    ("bad_robot_name.toml", ": robots[0].name: must match"),
    ("bad_scene_name.toml", ": name: must match [a-z0-9-]+"),
    ("horizon_zero.toml", ": spec.horizon: must be from 1 to 128, got 0"),
    ("horizon_float.toml", ": spec.horizon: must be an integer"),
    ("bad_method.toml", ': planner.method: must be one of fast, paper, got "exact"'),
    ("base_depth_gt_max.toml", ": planner.base_depth: must not exceed max_depth 4, got 5"),
    ("max_depth_too_big.toml", ": planner.max_depth: must be from 1 to 12, got 13"),
    ("time_limit_zero.toml", ": planner.time_limit_s: must be > 0"),
    ("workers_negative.toml", ": planner.workers: must be >= 0"),
    ("start_outside.toml", ": robots[0].start: outside the world bounds"),
    ("region_outside.toml", ": regions[1]: region"),
    ("start_in_obstacle.toml", ": robots[0].start: robot x at [8, 2, 3]"),
    ("start_radius_touches.toml", ": robots[0].start: robot x at [7.4, 2, 3] with radius 0.2"),
    ("formula_syntax.toml", ": spec.formula: "),
    ("formula_unknown_name.toml", ": spec.formula: visible(x,Q): unknown name 'Q'"),
    ("formula_region_as_robot.toml", ": spec.formula: visible(R,G): 'R' must be a robot"),
    ("version_2.toml", ": version: unsupported format version 2"),
    ("missing_spec.toml", ": spec: missing"),
    ("no_robots.toml", ": robots: at least one robot"),
    ("robots_table.toml", ": robots: must be an array"),
    ("dimensions_4.toml", ": world.dimensions: must be 2 or 3, got 4"),
    ("unknown_obstacle_type.toml", ": obstacles[1].type: must be one of box, heightmap"),
    ("heights_ragged.toml", ": obstacles[1].heights[2]: ragged grid"),
    ("heights_one_row.toml", ": obstacles[1].heights: needs at least 2 rows"),
    ("heights_negative_size.toml", ": obstacles[1].max: must exceed min [16, 0]"),
    ("heights_and_file.toml", ": obstacles[1].heights: give either heights"),
    ("png_missing.toml", ": obstacles[1].file: file not found"),
    (
        "png_rgb.toml",
        ": obstacles[1].file: must be an 8- or 16-bit grayscale PNG, got image mode RGB",
    ),
    ("png_corrupt.toml", ": obstacles[1].file: cannot read the image"),
    ("png_no_height_max.toml", ": obstacles[1].height_max: missing"),
    ("mesh_missing.toml", ": obstacles[1].file: file not found"),
    ("mesh_open.toml", "is not closed (watertight): every edge must be shared by exactly two "
     "triangles; set closed = false to use its triangles as open surfaces"),
    ("mesh_empty.toml", ": obstacles[1].file: no triangles in the mesh"),
    ("mesh_closed_not_bool.toml", ': obstacles[1].closed: must be true or false, got a string "no"'),
    ("mesh_garbage.toml", ": obstacles[1].file: "),
    ("mesh_bad_scale.toml", ": obstacles[1].scale: must be > 0"),
    ("turbine_rotor_too_big.toml", ": obstacles[1].rotor_radius: must be below hub_height 5"),
    ("turbine_missing_position.toml", ": obstacles[1].position: missing"),
    ("heightmap_in_2d.toml", ": obstacles[0].type: only box obstacles are allowed in a 2D scene"),
    ("empty_file.toml", ": version: missing"),
    ("not_utf8.toml", ": not UTF-8 text"),
]


def test_corpus_table_covers_every_file() -> None:
    assert sorted(name for name, _ in CORPUS) == sorted(p.name for p in BAD.glob("*.toml"))
    assert len(CORPUS) >= 15


def run_cli(capsys, *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("tty", [False, True], ids=["pipe", "terminal"])
@pytest.mark.parametrize(("name", "expected"), CORPUS, ids=[n for n, _ in CORPUS])
def test_malformed_scene_gives_one_error_line_and_exit_2(
    capsys, monkeypatch, name: str, expected: str, tty: bool
):
    monkeypatch.setattr("execution.cli.stderr_is_tty", lambda: tty)
    path = f"tests/data/bad_scenes/{name}"
    code, out, err = run_cli(capsys, "validate", str(REPO / path))
    assert code == 2
    assert out == ""
    lines = err.splitlines()
    assert "Traceback" not in err
    assert lines[0].startswith(PREFIX + str(REPO / path) + ": ")
    assert expected in lines[0], lines[0]
    if tty and ": spec.formula: " in lines[0]:  # on a terminal: the formula, a caret under it
        assert len(lines) == 3 and lines[2].strip() == "^"
        column = int(lines[0].rsplit("(column ", 1)[1].rstrip(")")) - 1
        assert lines[2].index("^") == lines[1].index(lines[1].strip()) + column
    else:
        assert len(lines) == 1


@pytest.mark.parametrize(
    "name", ["min_ge_max.toml", "formula_unknown_name.toml", "toml_syntax.toml", "mesh_open.toml"]
)
def test_real_command_line_prints_no_traceback(name: str) -> None:
    path = f"tests/data/bad_scenes/{name}"
    proc = subprocess.run(
        [sys.executable, "-m", "execution", "validate", path],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=HANG_S,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stdout == "" and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"{PREFIX}{path}: ")
    expected = dict(CORPUS)[name]
    assert expected in proc.stderr.splitlines()[0]


SCENES = sorted((REPO / "scenes").glob("*.toml")) + sorted(
    (REPO / "tests" / "data" / "scenes").glob("*.toml")
)


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.name)
def test_validate_summarises_every_good_scene(capsys, path: Path) -> None:
    code, out, err = run_cli(capsys, "validate", str(path))
    assert code == 0 and err == ""
    scene = load_scene(path)
    lines = out.splitlines()
    info = dict(line.split(": ", 1) for line in lines if not line.startswith("  "))
    assert info["scene"] == scene.name
    assert info["dimensions"] == str(scene.dimensions)
    assert info["robots"] == str(len(scene.robots))
    assert info["regions"] == str(len(scene.regions))
    assert info["formula"] == scene.spec.formula
    h = scene.spec.horizon
    assert info["horizon"] == (str(h) if h else f"grows (at most {HORIZON_CAP})")
    assert info["obstacles"].startswith(str(len(scene.obstacles)))
    for kind, n in scene.obstacle_counts().items():
        assert f"{kind} {n}" in info["obstacles"]
    for r in scene.robots:
        assert any(line.startswith(f"  {r.name}: start [") for line in lines)


def test_validate_counts_triangles_independently(capsys) -> None:
    path = REPO / "tests" / "data" / "scenes" / "box_wall_3d.toml"
    _, out, _ = run_cli(capsys, "validate", str(path))
    assert "triangles: 24" in out.splitlines()  # two boxes
    path = REPO / "tests" / "data" / "scenes" / "turbine.toml"
    _, out, _ = run_cli(capsys, "validate", str(path))
    # tower: a 16-gon frustum, 32 side + 2 x 14 cap triangles; nacelle, hub, 3 blades: 5 x 12
    assert "triangles: 120" in out.splitlines()


def test_console_script_validates_the_paper_scenes() -> None:
    exe = Path(sys.executable).with_name("parkrangers")
    for name in ("wildlife_count.toml", "industrial_survey.toml"):
        proc = subprocess.run(
            [str(exe), "validate", f"scenes/{name}"],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=HANG_S,
        )
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout.startswith("scene: ")
