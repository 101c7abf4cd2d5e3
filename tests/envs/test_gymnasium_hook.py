"""``gymnasium.make("parkrangers/Drones-v0")`` in a fresh interpreter, without ``import envs``.

The installed ``parkrangers-gymnasium.pth`` (``envs/build_hook.py``) runs
``envs/gymnasium_hook.py`` at start-up; these tests start real interpreters of the project venv
from a directory outside the repository and look at what they import.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
import sysconfig
from pathlib import Path

import envs
from envs import build_hook, gymnasium_hook
from envs.config import EnvConfig
from tests.paths import HANG_S

PROBE = """
import json, sys
loaded_at_start = "envs" in sys.modules or "gymnasium" in sys.modules
import gymnasium
registered = "parkrangers/Drones-v0" in gymnasium.envs.registry
envs_before_make = "envs" in sys.modules
env = gymnasium.make("parkrangers/Drones-v0", max_steps=5)
obs, _ = env.reset(seed=0)
print(json.dumps({"loaded_at_start": loaded_at_start, "registered": registered,
                  "envs_before_make": envs_before_make, "cls": type(env.unwrapped).__name__,
                  "max_episode_steps": env.spec.max_episode_steps, "obs": list(obs.shape)}))
"""


def _probe(args: list[str], cwd: Path, stdin: str | None = None) -> dict:
    r = subprocess.run(
        [sys.executable, *args], cwd=cwd, input=stdin, capture_output=True, text=True,
        timeout=HANG_S,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def test_the_hook_agrees_with_the_package() -> None:
    assert gymnasium_hook.GYM_ID == envs.GYM_ID
    assert EnvConfig().max_steps == gymnasium_hook.MAX_EPISODE_STEPS
    module, cls = gymnasium_hook.ENTRY_POINT.split(":")
    assert getattr(importlib.import_module(module), cls).__name__ == "DronesGymEnv"


def test_the_start_up_file_is_installed_in_this_environment() -> None:
    pth = Path(sysconfig.get_paths()["purelib"]) / build_hook.PTH_NAME
    hook = Path(gymnasium_hook.__file__).read_text(encoding="utf-8")
    assert pth.read_text(encoding="utf-8") == build_hook.pth_line(hook), (
        f"{pth} is stale or missing: install the package again (pip install -e .)"
    )


def test_bare_make_in_a_fresh_interpreter_from_elsewhere(tmp_path) -> None:
    (tmp_path / "script.py").write_text(PROBE)
    for args, stdin in ((["-c", PROBE], None), (["script.py"], None), (["-"], PROBE)):
        got = _probe(args, tmp_path, stdin)
        assert got == {
            "loaded_at_start": False,  # the hook imports neither at start-up
            "registered": True,  # registered as gymnasium is imported
            "envs_before_make": False,  # the package is imported by make, not before
            "cls": "DronesGymEnv",
            "max_episode_steps": EnvConfig().max_steps,
            "obs": got["obs"],
        }, args
        assert got["obs"][0] >= 1


def test_hook_source_alone_registers_and_runs_once(tmp_path) -> None:
    """The ``.pth`` line executed twice (site may process a directory twice) adds one finder."""
    line = build_hook.pth_line(Path(gymnasium_hook.__file__).read_text(encoding="utf-8"))
    code = (
        f"{line}\n{line}\nimport sys\n"
        "n = sum(getattr(f, '__module__', '') == 'parkrangers_gymnasium_hook' for f in sys.meta_path)\n"
        "import gymnasium\n"
        "n_after = sum(getattr(f, '__module__', '') == 'parkrangers_gymnasium_hook'"
        " for f in sys.meta_path)\n"
        "import json; print(json.dumps([n, n_after,"
        " gymnasium.spec('parkrangers/Drones-v0').entry_point]))\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True,
        timeout=HANG_S,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads(r.stdout.strip().splitlines()[-1]) == [1, 0, gymnasium_hook.ENTRY_POINT]


def test_spec_of_the_hook_module_is_stdlib_only() -> None:
    """The hook runs in every interpreter of the environment: it may import only ``sys`` and
    ``importlib.util`` (checked on its source, not by convention).
    """
    spec = importlib.util.find_spec("envs.gymnasium_hook")
    assert spec is not None and spec.origin is not None
    source = Path(spec.origin).read_text(encoding="utf-8")
    imports = {ln.split()[1] for ln in source.splitlines() if ln.strip().startswith(("import ", "from "))}
    assert imports <= {"sys", "importlib.util"}, imports
