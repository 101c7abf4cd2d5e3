"""Seeded scene generators: the wind farm of the paper's industrial survey (section 5.1).

``windfarm()`` returns a TOML-ready scene document (the same dict ``tomllib`` would return for
the file); ``to_toml()`` writes it. ``scenes/make_windfarm.py`` wraps both; with the defaults it
regenerates ``scenes/industrial_survey.toml`` byte for byte.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

DRONE_NAMES = ("x", "y", "z", "w", "v", "u", "s", "t")


def grid_shape(n_turbines: int) -> tuple[int, int]:
    """(columns, rows) of the turbine grid: columns a power of two >= sqrt(n), rows to fit."""
    cols = 2 ** math.ceil(math.log2(max(1, math.ceil(math.sqrt(n_turbines)))))
    cols = max(cols, 2)
    return cols, math.ceil(n_turbines / cols)


def _terrain(rng: np.random.Generator, side: float, step: float, relief: float) -> np.ndarray:
    """(n, n) heights in [0, relief] m on a grid every ``step`` m: a few random long waves."""
    n = int(round(side / step)) + 1
    xs = np.linspace(0.0, side, n)
    X, Y = np.meshgrid(xs, xs)  # rows along y, columns along x
    h = np.zeros_like(X)
    for _ in range(5):
        kx, ky = rng.uniform(-1.0, 1.0, size=2) * (2 * np.pi / rng.uniform(50.0, 120.0))
        h += rng.uniform(0.5, 1.0) * np.sin(kx * X + ky * Y + rng.uniform(0, 2 * np.pi))
    h = (h - h.min()) / max(float(np.ptp(h)), 1e-9)
    return np.round(h * relief, 2)


def _terrain_min(heights: np.ndarray, step: float, x: float, y: float, r: float) -> float:
    """Lowest grid height among the grid squares touched by the square [x-r, x+r]x[y-r, y+r]."""
    n = heights.shape[0]
    i0, i1 = max(int((x - r) // step), 0), min(int((x + r) // step) + 1, n - 1)
    j0, j1 = max(int((y - r) // step), 0), min(int((y + r) // step) + 1, n - 1)
    return float(heights[j0 : j1 + 1, i0 : i1 + 1].min())


def _region_box(centre: np.ndarray, half: float) -> tuple[list[float], list[float]]:
    lo = [round(float(c) - half, 3) for c in centre]
    hi = [round(float(c) + half, 3) for c in centre]
    return lo, hi


def windfarm(
    n_turbines: int = 16,
    n_drones: int = 2,
    seed: int = 0,
    *,
    spacing: float = 32.0,
    height: float = 128.0,
    hub_height: float = 22.0,
    rotor_radius: float = 8.0,
    tower_radius: float = 1.2,
    jitter: float = 5.0,
    relief: float = 5.0,
    start_altitude: float = 60.0,
    horizon: int = 10,
) -> dict[str, Any]:
    """A wind farm scene document: turbines on rolling hills, two survey regions per turbine.

    Turbines stand on a ``cols`` x ``rows`` grid (see :func:`grid_shape`) with ``spacing`` m
    between columns over a square world of side ``cols * spacing``, each moved by up to
    ``jitter`` m, with hub heights ``hub_height`` +- 2 m, yaw 0 +- 20 degrees and a random
    rotor angle. Each turbine gets two 3 m cube regions at hub height on its rotor axis: one
    in front of the hub (8 m from the tower axis), one behind the nacelle (4.5 m); both clear
    of every part. The formula asks for one step at which every region is fully seen by some
    drone (paper eq. 10). Drones start at ``start_altitude``: x at the west edge, y at the east
    edge, further drones around the farm.

    Args:
        n_turbines: number of turbines (>= 1).
        n_drones: number of drones (1..8).
        seed: seed of the ``np.random.Generator`` for jitter, turbine angles and terrain.
        spacing, height, hub_height, rotor_radius, tower_radius, jitter, relief,
            start_altitude: sizes in metres (``relief``: terrain height range).
        horizon: plan steps.

    Returns:
        The scene document (version 1), ready for :func:`to_toml` or
        :func:`planner.scene.scene_from_dict`.
    """
    if n_turbines < 1 or not 1 <= n_drones <= len(DRONE_NAMES):
        raise ValueError(f"need n_turbines >= 1 and 1 <= n_drones <= 8, got {n_turbines}, "
                         f"{n_drones}")
    rng = np.random.default_rng(seed)
    cols, rows = grid_shape(n_turbines)
    side = cols * spacing
    step = 4.0
    heights = _terrain(rng, side, step, relief)
    turbines, regions = [], []
    for k in range(n_turbines):
        i, j = k % cols, k // cols
        x = (i + 0.5) * side / cols + rng.uniform(-jitter, jitter)
        y = (j + 0.5) * side / rows + rng.uniform(-jitter, jitter)
        base_z = _terrain_min(heights, step, x, y, tower_radius) - 0.5
        hub = hub_height + rng.uniform(-2.0, 2.0)
        yaw = rng.uniform(-20.0, 20.0)
        rotor = rng.uniform(0.0, 120.0)
        pos = [round(x, 2), round(y, 2), round(base_z, 2)]
        turbines.append({
            "type": "turbine", "position": pos, "hub_height": round(hub, 2),
            "rotor_radius": rotor_radius, "yaw_deg": round(yaw, 1), "rotor_deg": round(rotor, 1),
            "tower_radius": tower_radius, "blade_width": 1.2, "blade_thickness": 0.4,
        })
        u = np.array([math.cos(math.radians(round(yaw, 1))), math.sin(math.radians(round(yaw, 1))),
                      0.0])
        hub_pt = np.array(pos) + np.array([0.0, 0.0, round(hub, 2)])
        for label, offset in (("front", 8.0), ("back", -4.5)):
            lo, hi = _region_box(hub_pt + offset * u, 1.5)
            regions.append({"name": f"t{k + 1:02d}_{label}", "min": lo, "max": hi})
    drones = DRONE_NAMES[:n_drones]
    spots = [(0.06, 0.5), (0.94, 0.5), (0.5, 0.06), (0.5, 0.94),
             (0.06, 0.06), (0.94, 0.94), (0.06, 0.94), (0.94, 0.06)]
    robots = [{"name": d, "start": [round(fx * side, 2), round(fy * side, 2), start_altitude],
               "radius": 0.2} for d, (fx, fy) in zip(drones, spots)]
    terms = [
        "(" + " | ".join(f"visible({d}, {r['name']})" for d in drones) + ")" for r in regions
    ]
    depth = max(1, int(math.ceil(math.log2(side / 8.0))))
    return {
        "version": 1,
        "name": "industrial-survey" if (n_turbines, n_drones, seed) == (16, 2, 0)
        else f"windfarm-{n_turbines}t-{n_drones}d-s{seed}",
        "description": f"{len(drones)} drones survey {n_turbines} wind turbines on rolling hills: "
        "at one step every region around every turbine must be fully seen by some drone",
        "world": {"dimensions": 3, "bounds": [[0, 0, 0], [side, side, height]]},
        "spec": {"formula": "F (" + " & ".join(terms) + ")", "horizon": horizon},
        "planner": {"method": "fast", "encoding": "linear", "max_depth": depth + 2,
                    "base_depth": depth, "time_limit_s": 600, "workers": 0},
        "robots": robots,
        "regions": regions,
        "obstacles": [
            {"type": "heightmap", "min": [0, 0], "max": [side, side],
             "heights": heights.tolist()},
            *turbines,
        ],
    }


# ---------------------------------------------------------------------------------------------
# TOML writing (just what scene documents need: tables, arrays of tables, numbers, strings)


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"TOML scene values must be finite, got {v}")
        return str(int(v)) if v.is_integer() and abs(v) < 1e15 else repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        if v and all(isinstance(x, (list, tuple)) for x in v) and len(v) > 2:
            return "[\n" + "".join(f"    {_value(x)},\n" for x in v) + "]"
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} as a TOML value")


def _key_values(d: dict[str, Any]) -> list[str]:
    return [f"{k} = {_value(v)}" for k, v in d.items() if not isinstance(v, dict)]


def to_toml(doc: dict[str, Any], *, header: str = "") -> str:
    """Write a scene document as TOML (``header`` lines become ``#`` comments at the top).

    Top-level scalars first, then tables, then arrays of tables, all in the document's order.
    ``tomllib.loads(to_toml(doc)) == doc`` for documents of ints, floats, strings and lists.
    """
    out = [f"# {line}".rstrip() for line in header.splitlines()]
    out += _key_values({k: v for k, v in doc.items() if not _is_table_array(v)})
    for k, v in doc.items():
        if isinstance(v, dict):
            out += ["", f"[{k}]", *_key_values(v)]
    for k, v in doc.items():
        if _is_table_array(v):
            for item in v:
                out += ["", f"[[{k}]]", *_key_values(item)]
    return "\n".join(out) + "\n"


def _is_table_array(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)
