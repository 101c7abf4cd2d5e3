"""Obstacles added while an episode runs (``parkrangers run --add-obstacle``).

:func:`insert_box` puts a solid box into a running environment: a static PyBullet body (the
drones collide with it), the environment's ``planner.world.World`` (path-crossing checks),
and the atom monitor's world (the box blocks lines of sight from the next tick on). The
environment's ``add_obstacle`` method and ``reset(options={"add_obstacles": ...})`` use it;
``reset`` first takes out every box added in the previous episode and schedules the new ones (:func:`reset_obstacles`).
"""

from __future__ import annotations

from typing import Any

import pybullet as p

from envs.monitoring import AtomMonitor
from envs.world_bodies import build_bodies
from planner.core.errors import InputError
from planner.core.geometry import Box
from planner.core.model import Scene
from planner.world import World


def check_box(scene: Scene, box: object) -> Box:
    """``box`` as a Box of the scene's dimensions with positive extent (InputError if not)."""
    if not isinstance(box, Box):
        try:
            corners: Any = box
            box = Box.of(corners[0], corners[1])
        except (TypeError, ValueError, IndexError):
            raise InputError(f"must be a Box or (min, max), got {box!r}", field="obstacle") from None
    if box.dims != scene.dimensions or not all(b > a for a, b in zip(box.lo, box.hi)):
        raise InputError(
            f"must be a {scene.dimensions}D box of positive extent, got {box.to_json()}",
            field="obstacle",
        )
    return box


def insert_box(env: Any, box: Box) -> None:
    """Add the solid ``box`` to the running environment (module docstring)."""
    box = check_box(env.scene, box)
    env.scene = env.scene.with_box(box)
    _use_world(env, World(env.scene))
    engine = env.engine
    name = f"obstacle {len(env.scene.obstacles) - 1}"
    solids = [s for s in env.world.solids if s.name == name]
    new = build_bodies(engine._client(), solids, visual=True)  # noqa: SLF001
    engine.obstacles.update(new)
    env.added_bodies.extend(new)


def reset_obstacles(env: Any, scene: Scene, options: dict | None = None) -> dict[int, list[Box]]:
    """Take every added box out again (back to ``scene``'s own obstacles) and return the
    boxes ``options["add_obstacles"]`` (``[(tick, box), ...]``) schedules, by tick.
    """
    scheduled: dict[int, list[Box]] = {}
    for tick, box in (options or {}).get("add_obstacles", ()):
        scheduled.setdefault(int(tick), []).append(check_box(scene, box))
    if not env.added_bodies:
        return scheduled
    for body in env.added_bodies:
        p.removeBody(body, physicsClientId=env.engine._client())  # noqa: SLF001
        env.engine.obstacles.pop(body, None)
    env.added_bodies.clear()
    env.scene = scene
    _use_world(env, World(scene))
    return scheduled


def _use_world(env: Any, world: World) -> None:
    """Point the environment, its engine and its atom monitor at ``world``."""
    old = env.atom_monitor
    env.world = world
    env.atom_monitor = AtomMonitor(world, old.atoms, rays=old.rays)
    env.atom_monitor.rng = old.rng  # the ray stream goes on as it would have
    env.engine.use_world(world)  # clear boxes were checked against the old solids
