"""Seeded scene generators: the wind farm of the paper's industrial survey (section 5.1).

``windfarm()`` returns a TOML-ready scene document (the same dict ``tomllib`` would return for
the file); ``to_toml()`` writes it. ``scenes/make_windfarm.py`` wraps both; with the defaults it
regenerates ``scenes/industrial_survey.toml`` byte for byte.
"""

from __future__ import annotations

import json
import math
from collections import deque
from typing import Any

import numpy as np

from planner.core.geometry import Box
from planner.world import Occupancy, World

DRONE_NAMES = ("x", "y", "z", "w", "v", "u", "s", "t", "p", "q", "r", "m", "n", "o", "j", "k")
# drones' start spots as fractions of the world's x and y extent, in the order drones get them
DRONE_SPOTS = (
    (0.25, 0.05),
    (0.75, 0.05),
    (0.25, 0.95),
    (0.75, 0.95),
    (0.05, 0.5),
    (0.95, 0.5),
    (0.5, 0.05),
    (0.5, 0.95),
    # drones 9-16: the corners, then the quarter points of the west and east edges
    (0.05, 0.05),
    (0.95, 0.05),
    (0.05, 0.95),
    (0.95, 0.95),
    (0.05, 0.25),
    (0.95, 0.25),
    (0.05, 0.75),
    (0.95, 0.75),
)


def survey_formula(drones: list[str] | tuple[str, ...], regions: list[str]) -> str:
    """Paper eq. 10: at one step every region is fully seen by some drone,
    ``F (AND_r (OR_d visible(d, r)))``.
    """
    terms = ["(" + " | ".join(f"visible({d}, {r})" for d in drones) + ")" for r in regions]
    return "F (" + _conjunction(terms) + ")"


def _conjunction(terms: list[str], flat: int = 128) -> str:
    """``a & b & ...``; beyond ``flat`` terms grouped as a balanced tree of parentheses (the
    same formula: the parser's left-nested chain of 256+ terms would exceed its depth limit).
    """
    if len(terms) <= flat:
        return " & ".join(terms)
    half = len(terms) // 2
    return f"({_conjunction(terms[:half], flat)}) & ({_conjunction(terms[half:], flat)})"


def survey_depth(side: float) -> int:
    """``max_depth`` of a generated survey: two levels below 8 m cells over ``side`` m."""
    return max(1, int(math.ceil(math.log2(side / 8.0)))) + 2


def grid_shape(n_turbines: int) -> tuple[int, int]:
    """(columns, rows) of the turbine grid: columns a power of two >= sqrt(n), rows to fit."""
    cols = 2 ** math.ceil(math.log2(max(1, math.ceil(math.sqrt(n_turbines)))))
    cols = max(cols, 2)
    return cols, math.ceil(n_turbines / cols)


def _terrain(
    rng: np.random.Generator,
    side: float,
    step: float,
    *,
    relief: float,
    waves: tuple[float, float] = (50.0, 120.0),
) -> np.ndarray:
    """(n, n) heights in [0, relief] m on a grid every ``step`` m: five random waves with
    wavelengths in ``waves`` m.
    """
    n = int(round(side / step)) + 1
    xs = np.linspace(0.0, side, n)
    X, Y = np.meshgrid(xs, xs)  # rows along y, columns along x
    h = np.zeros_like(X)
    for _ in range(5):
        kx, ky = rng.uniform(-1.0, 1.0, size=2) * (2 * np.pi / rng.uniform(*waves))
        h += rng.uniform(0.5, 1.0) * np.sin(kx * X + ky * Y + rng.uniform(0, 2 * np.pi))
    h = (h - h.min()) / max(float(np.ptp(h)), 1e-9)
    return np.round(h * relief, 2)


def _terrain_min(
    heights: np.ndarray, step: float, centre: tuple[float, float], *, r: float
) -> float:
    """Lowest grid height among the grid squares touched by the square [x-r, x+r]x[y-r, y+r]."""
    x, y = centre
    n = heights.shape[0]
    i0, i1 = max(int((x - r) // step), 0), min(int((x + r) // step) + 1, n - 1)
    j0, j1 = max(int((y - r) // step), 0), min(int((y + r) // step) + 1, n - 1)
    return float(heights[j0 : j1 + 1, i0 : i1 + 1].min())


def region_box(centre: np.ndarray, half: float) -> tuple[list[float], list[float]]:
    """(min, max) of the cube of half side ``half`` m around ``centre``, rounded to mm."""
    lo = [round(float(c) - half, 3) for c in centre]
    hi = [round(float(c) + half, 3) for c in centre]
    return lo, hi


def windfarm(
    n_turbines: int = 16,
    n_drones: int = 2,
    seed: int = 0,
    *,
    spacing: float = 32.0,
    height: float | None = None,
    hub_height: float = 22.0,
    rotor_radius: float = 8.0,
    tower_radius: float = 1.2,
    jitter: float = 5.0,
    relief: float = 5.0,
    waves: tuple[float, float] = (50.0, 120.0),
    start_altitude: float = 52.0,
    horizon: int | None = None,
) -> dict[str, Any]:
    """A wind farm scene document: turbines on rolling hills, two survey regions per turbine.

    Turbines stand on a ``cols`` x ``rows`` grid (see :func:`grid_shape`) with ``spacing`` m
    between columns over a square world of side ``cols * spacing``, each moved by up to
    ``jitter`` m, with hub heights ``hub_height`` +- 2 m, yaw 0 +- 20 degrees and a random
    rotor angle. Each turbine gets two 3 m cube regions at hub height on its rotor axis: one
    in front of the hub (8 m from the tower axis), one behind the nacelle (4.5 m); both clear
    of every part. The formula asks for one step at which every region is fully seen by some
    drone (paper eq. 10). Drones start above the turbines at ``start_altitude``: x and y over
    the south edge at a quarter and three quarters of its length, further drones over the
    north edge, then the west/east/south/north edge middles, the corners and the quarter points
    of the west and east edges.

    Args:
        n_turbines: number of turbines (>= 1).
        n_drones: number of drones (1..16).
        seed: seed of the ``np.random.Generator`` for jitter, turbine angles and terrain.
        spacing, hub_height, rotor_radius, tower_radius, jitter, relief: sizes in metres
            (``relief``: terrain height range, ``waves``: range of its wavelengths).
        height: world height (default: the side, a cube).
        start_altitude: drones' start z, m (above the blade tips, below the views that see
            everything).
        horizon: plan steps (None: no ``spec.horizon``, the planner grows it).

    Returns:
        The scene document (version 1), ready for :func:`to_toml` or
        :func:`planner.scene.scene_from_dict`.
    """
    if n_turbines < 1 or not 1 <= n_drones <= len(DRONE_NAMES):
        raise ValueError(
            f"need n_turbines >= 1 and 1 <= n_drones <= {len(DRONE_NAMES)}, got {n_turbines}, {n_drones}"
        )
    rng = np.random.default_rng(seed)
    cols, rows = grid_shape(n_turbines)
    side = cols * spacing
    height = float(side if height is None else height)
    start_z = float(start_altitude)
    step = 4.0
    heights = _terrain(rng, side, step, relief=relief, waves=waves)
    turbines, regions = [], []
    for k in range(n_turbines):
        i, j = k % cols, k // cols
        x = (i + 0.5) * side / cols + rng.uniform(-jitter, jitter)
        y = (j + 0.5) * side / rows + rng.uniform(-jitter, jitter)
        base_z = _terrain_min(heights, step, (x, y), r=tower_radius) - 0.5
        hub = hub_height + rng.uniform(-2.0, 2.0)
        yaw = rng.uniform(-20.0, 20.0)
        rotor = rng.uniform(0.0, 120.0)
        pos = [round(x, 2), round(y, 2), round(base_z, 2)]
        turbines.append(
            {
                "type": "turbine",
                "position": pos,
                "hub_height": round(hub, 2),
                "rotor_radius": rotor_radius,
                "yaw_deg": round(yaw, 1),
                "rotor_deg": round(rotor, 1),
                "tower_radius": tower_radius,
                "blade_width": 1.2,
                "blade_thickness": 0.4,
            }
        )
        u = np.array(
            [math.cos(math.radians(round(yaw, 1))), math.sin(math.radians(round(yaw, 1))), 0.0]
        )
        hub_pt = np.array(pos) + np.array([0.0, 0.0, round(hub, 2)])
        for label, offset in (("front", 8.0), ("back", -4.5)):
            lo, hi = region_box(hub_pt + offset * u, 1.5)
            regions.append({"name": f"t{k + 1:02d}_{label}", "min": lo, "max": hi})
    drones = DRONE_NAMES[:n_drones]
    robots = [
        {"name": d, "start": [round(fx * side, 2), round(fy * side, 2), start_z], "radius": 0.2}
        for d, (fx, fy) in zip(drones, DRONE_SPOTS)
    ]
    return {
        "version": 1,
        "name": "industrial-survey"
        if (n_turbines, n_drones, seed) == (16, 2, 0)
        else f"windfarm-{n_turbines}t-{n_drones}d-s{seed}",
        "description": f"{len(drones)} drones survey {n_turbines} wind turbines on rolling hills: "
        "at one step every region around every turbine must be fully seen by some drone",
        "world": {"dimensions": 3, "bounds": [[0, 0, 0], [side, side, height]]},
        "spec": {
            "formula": survey_formula(drones, [str(r["name"]) for r in regions]),
            **({"horizon": horizon} if horizon is not None else {}),
        },
        "planner": {
            "method": "fast",
            "encoding": "linear",
            "max_depth": survey_depth(side),
            "time_limit_s": 600,
            "workers": 0,
        },
        "robots": robots,
        "regions": regions,
        "obstacles": [
            {"type": "heightmap", "min": [0, 0], "max": [side, side], "heights": heights.tolist()},
            *turbines,
        ],
    }


# ---------------------------------------------------------------------------------------------
# TOML writing (just what scene documents need: tables, arrays of tables, numbers, strings)


def _value(v: Any) -> str:
    if isinstance(v, np.generic):  # numpy scalars (np.float64 is a float, repr differs)
        v = v.item()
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


# ---------------------------------------------------------------------------------------------
# Solvability witness for survey scenes


def base_cells_reachable(world: Any, start: Any, radius: float, *, steps: int) -> dict:
    """BFS over the free cells of the uniform base lattice from the cell holding ``start``.

    Returns:
        ``{(i, j, k): distance}`` for every free base cell reachable in <= ``steps`` moves
        between face-adjacent free base cells (a path of leaves in any refinement).
    """
    scene = world.scene
    # a uniform grid two levels above max_depth (8 m cells on the generated farms)
    n = 2 ** max(scene.planner.base_depth, scene.planner.max_depth - 2)
    lo, size = scene.bounds.lo_arr, scene.bounds.size / n

    def box(c: tuple[int, ...]) -> Box:
        return Box(tuple(lo + np.array(c) * size), tuple(lo + (np.array(c) + 1) * size))

    first = tuple(min(int((p - a) // s), n - 1) for p, a, s in zip(start, lo, size))
    free: dict[tuple[int, ...], bool] = {}

    def is_free(c: tuple[int, ...]) -> bool:
        if c not in free:
            free[c] = world.box_occupancy(box(c), radius=radius) == Occupancy.FREE
        return free[c]

    if not is_free(first):
        return {}
    dist = {first: 0}
    queue = deque([first])
    while queue:
        c = queue.popleft()
        if dist[c] == steps:
            continue
        for axis in range(len(c)):
            for d in (-1, 1):
                nb = tuple(v + d if i == axis else v for i, v in enumerate(c))
                if 0 <= nb[axis] < n and nb not in dist and is_free(nb):
                    dist[nb] = dist[c] + 1
                    queue.append(nb)
    return {c: (d, box(c)) for c, d in dist.items()}


def survey_witness(scene: Any, world: Any = None) -> dict[str, Any] | None:
    """Certificate that a survey scene (``F (AND_r OR_d visible(d, r))``) has a plan.

    Looks for one free base-lattice cell per drone, reachable within the horizon, such that
    every region is FULL (``World.hull_free``) from at least one drone's cell. Such cells make
    a plan: each drone flies its BFS path and waits; at the last arrival every region is seen.

    Returns:
        ``{"steps": k, "cells": {drone: {"cell": box json, "steps": d, "sees": [...]}}}`` or
        None when no assignment exists on the base lattice (the scene may still be solvable
        after refinement).
    """
    world = World(scene) if world is None else world
    names = [r.name for r in scene.regions]
    options: list[list[tuple[int, frozenset[str], Any]]] = []
    for robot in scene.robots:
        steps = scene.spec.horizon_bound
        reach = base_cells_reachable(world, robot.start, robot.radius, steps=steps)
        best: dict[frozenset[str], tuple[int, Any]] = {}
        for _c, (d, box) in sorted(reach.items(), key=lambda kv: kv[1][0]):
            seen = frozenset(n for n, r in zip(names, scene.regions) if world.hull_free(box, r.box))
            if seen and seen not in best:
                best[seen] = (d, box)
        # keep only sets not dominated by a superset reachable as fast
        opts = [(d, s, b) for s, (d, b) in best.items()]
        opts = [o for o in opts if not any(p[1] > o[1] and p[0] <= o[0] for p in opts)]
        options.append(sorted(opts, key=lambda o: (o[0], -len(o[1]))))
    everything = frozenset(names)
    found: list[Any] = []
    rest = [
        frozenset().union(*(o[1] for opts in options[k:] for o in opts))
        for k in range(len(options) + 1)
    ]

    def search(k: int, seen: frozenset[str], chosen: list, *, worst: int) -> None:
        if found and worst >= found[0][0] or seen | rest[k] != everything:
            return
        if k == len(options):
            if seen == everything:
                found[:] = [(worst, list(chosen))]
            return
        for d, s, b in options[k]:
            search(k + 1, seen | s, [*chosen, (d, s, b)], worst=max(worst, d))

    search(0, frozenset(), [], worst=0)
    if not found:
        return None
    worst, chosen = found[0]
    return {
        "steps": worst,
        "cells": {
            r.name: {"cell": b.to_json(), "steps": d, "sees": sorted(s)}
            for r, (d, s, b) in zip(scene.robots, chosen)
        },
    }
