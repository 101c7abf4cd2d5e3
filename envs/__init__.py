"""PyBullet drone teams as PettingZoo (parallel and AEC) and Gymnasium environments.

``parallel_env(scene=PATH_OR_SCENE, **options)`` is the PettingZoo ``ParallelEnv``
(:class:`envs.parallel.ParkRangersParallelEnv`, whose docstring is the spec); ``env(...)`` is
its AEC form with PettingZoo's standard wrappers, ``raw_env(...)`` the AEC form without the
action-clipping wrapper. Importing the package registers the Gymnasium id
``parkrangers/Drones-v0`` (:class:`envs.gym_env.DronesGymEnv`, all drones under one policy).
"""

from __future__ import annotations

import gymnasium
from pettingzoo.utils import wrappers
from pettingzoo.utils.conversions import parallel_to_aec

from envs.parallel import ParkRangersParallelEnv
from planner.errors import InputError

GYM_ID = "parkrangers/Drones-v0"

DronesEnv = ParkRangersParallelEnv


def parallel_env(scene=None, **options) -> ParkRangersParallelEnv:
    """The PettingZoo ``ParallelEnv`` for a scene (path or ``planner.scene.Scene``)."""
    if scene is None:
        from envs.gym_env import DEFAULT_SCENE, default_scene_path

        scene = default_scene_path()
        if scene is None:
            raise InputError(
                f"no scene given and the default scenes/{DEFAULT_SCENE} was not found",
                field="scene",
            )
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
