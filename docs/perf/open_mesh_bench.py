"""Measure a 100k-triangle open mesh (``closed = false``) through validate, plan, check and run.

Usage: .venv/bin/python docs/perf/open_mesh_bench.py [--out DIR] [--grid N] [--seed S]

Writes DIR/noisy_wall.obj: a noisy subdivided vertical sheet (an N x N vertex grid, 2 (N-1)^2
triangles; N = 225 gives 100,352) standing across a 40 x 40 x 16 m world at x ~ 20, displaced
along x by seeded smooth bumps plus 2 cm noise (a photogrammetry-like surface, open, not
watertight), and DIR/noisy_wall.toml: a drone that must stay hidden from R behind the sheet and
fully see G on its own side. Then runs each CLI command in a fresh process under
``/usr/bin/time -v`` and prints its wall time and peak resident memory.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

SCENE = """version = 1
name = "noisy-wall"
description = "a {tris}-triangle open mesh (noisy sheet, closed = false) between the drone and R"

[world]
dimensions = 3
bounds = [[0, 0, 0], [40, 40, 16]]

[spec]
formula = "G !visible(x, R) & F visible(x, G)"
horizon = 4

[planner]
max_depth = 4
base_depth = 2

[[robots]]
name = "x"
start = [6, 6, 5]
radius = 0.2

[[regions]]
name = "R"
min = [30, 16, 2]
max = [36, 24, 6]

[[regions]]
name = "G"
min = [4, 30, 2]
max = [8, 34, 5]

[[obstacles]]
type = "mesh"
file = "noisy_wall.obj"
closed = false
"""


def write_mesh(path: Path, n: int, seed: int) -> int:
    """The noisy sheet as an OBJ; returns its triangle count."""
    import trimesh

    rng = np.random.default_rng(seed)
    y, z = np.meshgrid(np.linspace(-1, 41, n), np.linspace(-1, 17, n), indexing="ij")
    bumps = sum(
        rng.uniform(0.3, 1.0)
        * np.sin(rng.uniform(0.1, 0.6) * y + rng.uniform(0, 6))
        * np.cos(rng.uniform(0.1, 0.6) * z + rng.uniform(0, 6))
        for _ in range(4)
    )
    x = 20.0 + bumps + rng.normal(0, 0.02, y.shape)
    v = np.stack([x, y, z], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1), indexing="ij")
    a = (i * n + j).ravel()
    b, c, d = a + n, a + n + 1, a + 1
    f = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    trimesh.Trimesh(v, f, process=False).export(str(path))
    return len(f)


def measure(cmd: list[str]) -> tuple[int, float, float]:
    """(exit code, wall s, peak RSS MB) of one command in a fresh process."""
    t = time.perf_counter()
    proc = subprocess.run(["/usr/bin/time", "-v", *cmd], capture_output=True, text=True)
    wall = time.perf_counter() - t
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", proc.stderr)
    return proc.returncode, wall, (int(m.group(1)) / 1024 if m else float("nan"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="/tmp/noisy-wall")
    ap.add_argument("--grid", type=int, default=225)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    tris = write_mesh(out / "noisy_wall.obj", args.grid, args.seed)
    scene = out / "noisy_wall.toml"
    scene.write_text(SCENE.format(tris=tris))
    exe = [sys.executable, "-m", "execution"]
    plan = str(out / "plan.json")
    steps = [
        ("validate", [*exe, "validate", str(scene)]),
        ("plan", [*exe, "plan", str(scene), "--out", plan]),
        ("check", [*exe, "check", str(scene), plan]),
        (
            "run",
            [
                *exe,
                "run",
                str(scene),
                "--plan",
                plan,
                "--report",
                str(out / "run.json"),
                "--record",
                str(out / "run.rrd"),
            ],
        ),  # fmt: skip
    ]
    print(f"{tris} triangles, {(out / 'noisy_wall.obj').stat().st_size / 1e6:.1f} MB OBJ")
    for name, cmd in steps:
        rc, wall, mb = measure(cmd)
        print(f"{name:9s} exit {rc}  wall {wall:7.1f} s  peak RSS {mb:7.0f} MB")


if __name__ == "__main__":
    main()
