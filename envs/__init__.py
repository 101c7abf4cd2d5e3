"""PyBullet drone teams as PettingZoo (parallel and AEC) and Gymnasium environments.

``parallel_env(scene=PATH_OR_SCENE, **options)`` is the PettingZoo ``ParallelEnv``
(:class:`envs.parallel.ParkRangersParallelEnv`, whose docstring is the spec); ``env(...)`` is
its AEC form with PettingZoo's standard wrappers, ``raw_env(...)`` the AEC form without the
action-clipping wrapper. Importing the package registers the Gymnasium id
``parkrangers/Drones-v0`` (:class:`envs.gym_env.DronesGymEnv`, all drones under one policy).
"""

from __future__ import annotations

import os
import sys


def _import_pybullet_quietly() -> None:
    """Import pybullet with file descriptor 1 muted: its C extension prints a build banner to
    stdout on import, and our stdout stays machine-readable."""
    if "pybullet" in sys.modules:
        return
    try:
        sys.stdout.flush()
        saved, devnull = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    except (OSError, ValueError):  # no usable stdout: nothing to keep clean
        import pybullet  # noqa: F401

        return
    try:
        os.dup2(devnull, 1)
        import pybullet  # noqa: F401
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


_import_pybullet_quietly()

import gymnasium  # noqa: E402
from pettingzoo.utils import wrappers  # noqa: E402
from pettingzoo.utils.conversions import parallel_to_aec  # noqa: E402

from envs.parallel import ParkRangersParallelEnv  # noqa: E402

GYM_ID = "parkrangers/Drones-v0"

DronesEnv = ParkRangersParallelEnv


def parallel_env(scene=None, **options) -> ParkRangersParallelEnv:
    """The PettingZoo ``ParallelEnv`` for a scene (path or ``planner.scene.Scene``)."""
    if scene is None:
        from envs.gym_env import require_default_scene

        scene = require_default_scene()
    return ParkRangersParallelEnv(scene, **options)


def raw_env(scene=None, **options):
    """The AEC form (``parallel_to_aec``, which adds PettingZoo's order enforcing)."""
    return parallel_to_aec(parallel_env(scene, **options))


def env(scene=None, **options):
    """The AEC form with PettingZoo's standard wrapper for ``Box`` actions (clip + warn)."""
    return wrappers.ClipOutOfBoundsWrapper(raw_env(scene, **options))


def _register() -> None:
    if GYM_ID in gymnasium.envs.registry:
        return
    from envs.gym_env import default_scene_path

    path = default_scene_path()
    kwargs = {"scene": str(path)} if path is not None else {}
    gymnasium.register(id=GYM_ID, entry_point="envs.gym_env:DronesGymEnv", kwargs=kwargs)


_register()

__all__ = ["GYM_ID", "DronesEnv", "ParkRangersParallelEnv", "env", "parallel_env", "raw_env"]
