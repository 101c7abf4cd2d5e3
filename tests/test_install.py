"""``pip install .`` (not editable) gives a working ``parkrangers`` from any directory.

The package is built from a copy of the source tree and installed, without network and
without dependencies, into a fresh venv that sees the project venv's packages (numpy, z3, ...)
through a ``.pth`` line (so the project's own editable install is not visible). The smoke test
runs from a folder outside the repository: the command, the shipped scenes as package data
(what ``bench`` and the Gymnasium default scene use), a bare ``gymnasium.make`` of the
registered id and a plan of a shipped scene.
"""

from __future__ import annotations

import json
import shutil
import site
import subprocess
import sys
import venv

import pytest

from tests.paths import HANG_S, REPO

IGNORE = shutil.ignore_patterns(
    ".venv", ".git", "__pycache__", "*.egg-info", "build", "recordings", ".*_cache", ".hypothesis"
)


def _run(args, cwd, env=None) -> subprocess.CompletedProcess:
    r = subprocess.run(
        [str(a) for a in args], cwd=cwd, capture_output=True, text=True, timeout=HANG_S, env=env
    )
    assert r.returncode == 0, (args, r.stdout[-2000:], r.stderr[-3000:])
    return r


@pytest.mark.slow
def test_non_editable_install_works_from_any_directory(tmp_path) -> None:
    src = tmp_path / "src"
    shutil.copytree(REPO, src, ignore=IGNORE)
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=False)
    py = env_dir / "bin" / "python"
    target = _run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path)
    project_site = [p for p in site.getsitepackages() if p.endswith("site-packages")][0]
    with open(f"{target.stdout.strip()}/project.pth", "w") as fh:
        fh.write(project_site + "\n")
    _run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            py,
            "install",
            "-q",
            "--no-deps",
            "--no-build-isolation",
            "--no-index",
            src,
        ],
        tmp_path,
    )
    away = tmp_path / "elsewhere"
    away.mkdir()
    exe = env_dir / "bin" / "parkrangers"
    env = {"PATH": f"{env_dir / 'bin'}:/usr/bin:/bin", "HOME": str(tmp_path)}
    where = _run(
        [
            py,
            "-c",
            "import planner, scenes, envs.config as c; print(planner.__file__);"
            " print(scenes.shipped('wildlife_count.toml')); print(c.default_scene_path())",
        ],
        away,
        env,
    ).stdout.split()
    assert all(w.startswith(str(env_dir)) for w in where), where  # the install, not the source
    assert where[1] == where[2]  # the Gymnasium default scene is the installed package data
    made = _run(  # no `import envs`: the installed parkrangers-gymnasium.pth registers the id
        [
            py,
            "-c",
            "import sys, gymnasium; e = gymnasium.make('parkrangers/Drones-v0');"
            " print(sys.modules[type(e.unwrapped).__module__].__file__)",
        ],
        away,
        env,
    ).stdout.split()
    assert made[-1].startswith(str(env_dir)), made
    assert _run([exe, "--version"], away, env).stdout.strip() == "parkrangers 0.1.0"
    for name in ("wildlife_count.toml", "industrial_survey.toml"):
        r = _run([exe, "validate", "--json", f"{where[1].rsplit('/', 1)[0]}/{name}"], away, env)
        assert json.loads(r.stdout)["valid"]
    r = _run([exe, "plan", where[1], "--out", "p.json", "--workers", "1"], away, env)
    assert r.stdout.strip() == "p.json"
    assert _run([exe, "check", where[1], "p.json"], away, env).stdout.startswith("valid")
    from execution.bench import DEFAULT_SCENES

    assert [s.rsplit("/", 1)[1] for s in DEFAULT_SCENES] == [
        "wildlife_count.toml",
        "industrial_survey.toml",
    ]
