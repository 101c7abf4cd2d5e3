"""``--executor`` / ``--ray-address`` and ``[planner] executor``: bad values are one error line,
exit 2, before any work (no Ray is started here; tests/planner/visibility/test_ray_pool.py runs
the Ray executor itself).
"""

from __future__ import annotations

import importlib.util

import pytest

from execution.cli import main
from planner.scene import load_scene
from planner.scene.build import save_scene
from tests.paths import EXECUTION_DATA as DATA

WALL = DATA / "wall_one.toml"


def _error_line(capsys, argv) -> str:
    assert main([str(a) for a in argv]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("parkrangers: error: "), err
    return err[0]


def _scene_with(tmp_path, text: str):
    src = WALL.read_text().replace("[planner]\n", f"[planner]\n{text}\n", 1)
    path = tmp_path / "s.toml"
    path.write_text(src)
    return path


@pytest.mark.parametrize("command", ["plan", "label", "run", "bench"])
def test_an_address_needs_the_ray_executor(capsys, tmp_path, command):
    argv = {
        "plan": ["plan", WALL],
        "label": ["label", WALL, "--pairs", tmp_path / "none.json"],
        "run": ["run", WALL],
        "bench": ["bench", "--scenes", WALL],
    }[command]
    line = _error_line(capsys, [*argv, "--ray-address", "10.0.0.1:6379"])
    assert line == (
        "parkrangers: error: --ray-address: needs --executor ray "
        "(or [planner] executor = \"ray\"), got '10.0.0.1:6379'"
    )


def test_a_malformed_address_is_bad_input(capsys):
    line = _error_line(capsys, ["plan", WALL, "--executor", "ray", "--ray-address", ""])
    assert line == "parkrangers: error: --ray-address: must be host:port, got ''"


def test_an_unknown_executor_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["plan", str(WALL), "--executor", "spark"])
    assert exit_info.value.code == 2
    assert capsys.readouterr().err == (
        "parkrangers: error: argument --executor: invalid choice: 'spark' "
        "(choose from 'local', 'ray')\n"
    )


def test_scene_fields_are_validated(capsys, tmp_path):
    line = _error_line(capsys, ["plan", _scene_with(tmp_path, 'executor = "spark"')])
    assert line.endswith(': planner.executor: must be one of local, ray, got "spark"')
    line = _error_line(capsys, ["plan", _scene_with(tmp_path, 'ray_address = "h:1"')])
    assert ": planner.ray_address: needs executor = \"ray\"" in line


def test_ray_missing_is_one_line(capsys, tmp_path, monkeypatch):
    real = importlib.util.find_spec
    monkeypatch.setattr(
        importlib.util, "find_spec", lambda name, *a: None if name == "ray" else real(name, *a)
    )
    line = _error_line(capsys, ["plan", WALL, "--executor", "ray"])
    assert line == (
        "parkrangers: error: --executor: executor 'ray' needs the ray package: "
        "pip install 'parkrangers[ray]'"
    )
    scene = _scene_with(tmp_path, 'executor = "ray"')
    line = _error_line(capsys, ["plan", scene])
    assert line.startswith(f"parkrangers: error: {scene}: planner.executor: executor 'ray' needs")
    # --executor local on the command line wins over the scene: no Ray needed
    out = tmp_path / "p.json"
    assert main(["plan", str(scene), "--executor", "local", "--out", str(out)]) == 0


def test_executor_and_address_survive_a_save(tmp_path):
    scene = load_scene(_scene_with(tmp_path, 'executor = "ray"\nray_address = "head:6379"'))
    assert (scene.planner.executor, scene.planner.ray_address) == ("ray", "head:6379")
    save_scene(scene, tmp_path / "again.toml")
    again = load_scene(tmp_path / "again.toml")
    assert again.planner == scene.planner
