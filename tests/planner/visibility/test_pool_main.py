"""The library works from a plain script, ``python -``, ``python -c`` and a notebook-like exec.

Worker processes re-run the parent's ``__main__``; where that would re-run the user's work (a
script without a ``__main__`` guard) or cannot work (``python -``), labelling stays in the
process (``planner.visibility.pool.pool_usable``). Each form runs in a fresh interpreter and
must give the labels of one worker, and plan.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

from tests.paths import DATA, HANG_S, REPO

SNIPPET = textwrap.dedent(
    f"""
    import numpy as np
    from planner.core.geometry import Box
    from planner.scene import load_scene
    from planner.solve import solve_scene
    from planner.visibility import label_pairs
    from planner.visibility.pool import MIN_POOL_PAIRS, pool_usable
    from planner.world import World

    scene = load_scene({str(DATA / "scenes" / "box_wall_3d.toml")!r})
    world = World(scene)
    rng = np.random.default_rng(5)
    lo = rng.uniform(0, 12, (MIN_POOL_PAIRS + 8, 2, 3))
    pairs = [(Box(tuple(a), tuple(a + 1.5)), Box(tuple(b), tuple(b + 2.0))) for a, b in lo]
    labels = label_pairs(world, pairs, workers=2)
    result = solve_scene(scene, workers=2, time_limit_s=1e6)
    print("pool", pool_usable())
    print("labels", " ".join(lab.status.value for lab in labels))
    print("plan", result.status)
    """
)

NOTEBOOK = textwrap.dedent(
    """
    import sys, types
    cell = sys.stdin.read()
    main = types.ModuleType("__main__")  # like IPython: a main module without a file
    sys.modules["__main__"] = main
    exec(compile(cell, "<cell 1>", "exec"), main.__dict__)
    """
)

GUARDED = (
    "def main():\n"
    + textwrap.indent(SNIPPET, "    ")
    + "\n\nif __name__ == '__main__':\n    main()\n"
)


def _run(form: str, tmp_path) -> str:
    script = tmp_path / "snippet.py"
    if form == "script":
        script.write_text(SNIPPET)
        args, stdin = [str(script)], None
    elif form == "guarded script":
        script.write_text(GUARDED)
        args, stdin = [str(script)], None
    elif form == "stdin":
        args, stdin = ["-"], SNIPPET
    elif form == "-c":
        args, stdin = ["-c", SNIPPET], None
    else:
        args, stdin = ["-c", NOTEBOOK], SNIPPET
    proc = subprocess.run(
        [sys.executable, *args],
        input=stdin,
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env={"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"},
        timeout=HANG_S,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


@pytest.fixture(scope="module")
def reference() -> list[str]:
    import numpy as np

    from planner.core.geometry import Box
    from planner.scene import load_scene
    from planner.visibility import label_pairs
    from planner.visibility.pool import MIN_POOL_PAIRS
    from planner.world import World

    world = World(load_scene(DATA / "scenes" / "box_wall_3d.toml"))
    rng = np.random.default_rng(5)
    lo = rng.uniform(0, 12, (MIN_POOL_PAIRS + 8, 2, 3))
    pairs = [(Box(tuple(a), tuple(a + 1.5)), Box(tuple(b), tuple(b + 2.0))) for a, b in lo]
    return [lab.status.value for lab in label_pairs(world, pairs, workers=1)]


@pytest.mark.parametrize(
    ("form", "pooled"),
    [
        ("script", False),
        ("stdin", False),
        ("-c", True),
        ("notebook", True),
        ("guarded script", True),
    ],
)
def test_every_way_of_running_python_labels_and_plans(form, pooled, tmp_path, reference) -> None:
    out = dict(line.split(" ", 1) for line in _run(form, tmp_path).strip().splitlines())
    assert out["pool"] == str(pooled)  # a process pool wherever one can start
    assert out["labels"].split() == reference
    assert out["plan"] == "found"


@pytest.mark.parametrize("form", ["script", "stdin"])
def test_the_readme_snippet_runs_pasted_into_a_script(form, tmp_path) -> None:
    import re

    readme = (REPO / "README.md").read_text(encoding="utf-8")
    code = re.search(r"```python\n(.*?)```", readme, flags=re.S).group(1)
    code += "\nprint('status', result.status)\n"
    script = tmp_path / "pasted.py"
    script.write_text(code)
    args, stdin = ([str(script)], None) if form == "script" else (["-"], code)
    proc = subprocess.run(
        [sys.executable, *args],
        input=stdin,
        capture_output=True,
        text=True,
        cwd=REPO,  # the snippet names scenes/wildlife_count.toml
        timeout=HANG_S,
    )
    assert proc.returncode == 0 and "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert "status found" in proc.stdout
