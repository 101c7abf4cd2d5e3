"""PyBullet drone teams as PettingZoo (parallel and AEC) and Gymnasium environments.

``parallel_env(scene=PATH_OR_SCENE, **options)`` is the PettingZoo ``ParallelEnv``
(:class:`envs.parallel.ParkRangersParallelEnv`, whose docstring is the spec); ``env(...)`` is
its AEC form with PettingZoo's standard wrappers, ``raw_env(...)`` the AEC form without the
action-clipping wrapper. Importing the package registers the Gymnasium id
``parkrangers/Drones-v0`` (:class:`envs.gym_env.DronesGymEnv`, all drones under one policy);
so does importing ``gymnasium`` anywhere in an environment where the package is installed
(``parkrangers-gymnasium.pth``, :mod:`envs.gymnasium_hook`; Gymnasium 1.x has no plugin
entry points), and ``gymnasium.make("envs:parkrangers/Drones-v0")`` works where start-up
files are off. ``vector_env(n, scene, **options)`` runs n
copies of the Gymnasium form in parallel (``gymnasium.vector.AsyncVectorEnv``).

Modules: :mod:`envs.config` (options), :mod:`envs.spaces` (observation / action layout),
:mod:`envs.engine` (the PyBullet team: :mod:`envs.quadrotor`, :mod:`envs.control`,
:mod:`envs.world_bodies`), :mod:`envs.monitoring` (atom values), :mod:`envs.rewards` (the
reward), :mod:`envs.parallel` (the env).
"""

from __future__ import annotations

import functools
import os
import sys
from pathlib import Path
from typing import Any


def _import_pybullet_quietly() -> None:
    """Import pybullet with file descriptor 1 muted: its C extension prints a build banner to
    stdout on import, and our stdout stays machine-readable.
    """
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
from pettingzoo.utils.env import AECEnv  # noqa: E402

from envs import gymnasium_hook  # noqa: E402
from envs.config import EnvConfig, require_default_scene  # noqa: E402
from envs.parallel import ParkRangersParallelEnv  # noqa: E402
from planner.core.errors import InputError  # noqa: E402
from planner.scene import Scene  # noqa: E402

GYM_ID = gymnasium_hook.GYM_ID


def parallel_env(scene: str | Path | Scene | None = None, **options: Any) -> ParkRangersParallelEnv:
    """The PettingZoo ``ParallelEnv`` for a scene (path or ``planner.scene.Scene``; default:
    the shipped ``scenes/wildlife_count.toml``); ``options`` as for ``EnvConfig``.
    """
    if scene is None:
        scene = require_default_scene()
    return ParkRangersParallelEnv(scene, **options)


def raw_env(scene: str | Path | Scene | None = None, **options: Any) -> AECEnv:
    """The AEC form (``parallel_to_aec``, which adds PettingZoo's order enforcing)."""
    return parallel_to_aec(parallel_env(scene, **options))


def env(scene: str | Path | Scene | None = None, **options: Any) -> AECEnv:
    """The AEC form with PettingZoo's standard wrapper for ``Box`` actions (clip + warn)."""
    return wrappers.ClipOutOfBoundsWrapper(raw_env(scene, **options))


def vector_env(
    n: int,
    scene: str | Path | Scene | None = None,
    *,
    asynchronous: bool = True,
    context: str | None = None,
    **options: Any,
) -> gymnasium.vector.VectorEnv:
    """``n`` copies of the Gymnasium form (:class:`envs.gym_env.DronesGymEnv`) stepped in
    parallel: ``gymnasium.vector.AsyncVectorEnv`` (one process per copy; ``context`` is the
    multiprocessing start method, default the platform's) or, with ``asynchronous=False``,
    ``SyncVectorEnv``. ``reset(seed=s)`` seeds copy i with ``s + i``, so copy i steps exactly
    like a lone env reset with that seed.
    """
    from envs.gym_env import DronesGymEnv

    if int(n) < 1:
        raise InputError(f"must be at least 1, got {n}", field="n")
    make = functools.partial(DronesGymEnv, scene, **options)
    if asynchronous:
        return gymnasium.vector.AsyncVectorEnv([make] * int(n), context=context)
    return gymnasium.vector.SyncVectorEnv([make] * int(n))


def pettingzoo_vector_env(
    n: int, scene: str | Path | Scene | None = None, *, processes: bool = True, **options: Any
) -> gymnasium.vector.VectorEnv:
    """``n`` copies of the PettingZoo form as one SuperSuit vector env, one row per agent
    and copy (:func:`envs.pz_vector.pettingzoo_vector_env`; needs SuperSuit).
    """
    from envs.pz_vector import pettingzoo_vector_env as make

    return make(n, scene, processes=processes, **options)


def _register() -> None:
    """Register ``GYM_ID`` (:func:`envs.gymnasium_hook.register`, the one registration the
    start-up hook also makes); the default scene is looked up when the env is made, not here.

    ``max_episode_steps`` is the env's own default ``max_steps`` (the env truncates there and
    pays the finite-trace value; change the length with ``max_steps=``).
    """
    gymnasium_hook.register(gymnasium)


_register()

__all__ = [
    "GYM_ID",
    "EnvConfig",
    "ParkRangersParallelEnv",
    "env",
    "parallel_env",
    "pettingzoo_vector_env",
    "raw_env",
    "vector_env",
]
