"""examples/: the scenes load and have their pictures, the scene-building example plans and
flies, and the RL example's environment is valid (training itself needs the ``rl`` extra)."""

from __future__ import annotations

import ast
import runpy
import warnings

import pytest
from gymnasium.utils.env_checker import check_env

from planner.scene import load_scene
from tests.paths import REPO

EXAMPLES = REPO / "examples"
SCENES = sorted((EXAMPLES / "scenes").glob("*.toml"))
PNG = b"\x89PNG\r\n\x1a\n"


def test_there_are_2d_and_3d_example_scenes():
    assert {load_scene(p).dimensions for p in SCENES} == {2, 3}


@pytest.mark.parametrize("path", SCENES, ids=lambda p: p.stem)
def test_example_scene_loads_and_has_its_picture(path):
    scene = load_scene(path)
    assert scene.robots and scene.spec.formula
    picture = EXAMPLES / "pictures" / f"{path.stem}.png"
    assert picture.read_bytes()[:8] == PNG
    assert f"pictures/{path.stem}.png" in (EXAMPLES / "README.md").read_text()


def test_build_and_fly_plans_and_flies_to_satisfied(tmp_path, capsys):
    main = runpy.run_path(str(EXAMPLES / "build_and_fly.py"))["main"]
    assert main(["--plot", str(tmp_path / "run.png")]) == 0
    out = capsys.readouterr().out
    assert "plan: found" in out and "independent validation: valid" in out
    assert "verdict SATISFIED" in out
    assert (tmp_path / "run.png").read_bytes()[:8] == PNG


def test_rl_example_imports_lazily_and_its_env_passes_the_checker():
    path = EXAMPLES / "train_ppo.py"
    tree = ast.parse(path.read_text())
    top = {a.name.split(".")[0] for n in tree.body if isinstance(n, ast.Import) for a in n.names}
    top |= {n.module.split(".")[0] for n in tree.body if isinstance(n, ast.ImportFrom) and n.module}
    assert not top & {"torch", "stable_baselines3"}  # the extra is imported inside main()
    module = runpy.run_path(str(path))  # not as __main__: nothing is trained
    env = module["make_env"](module["SCENE"])
    assert env.spec.max_episode_steps == module["ENV_OPTIONS"]["max_steps"]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()
