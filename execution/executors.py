"""``--executor`` and ``--ray-address``: which engine computes a command's labels.

:func:`apply_executor` folds the options into the scene's ``[planner]`` table (the options win)
and checks them before any work: an address without the Ray executor, a malformed address, or
the Ray executor without the ``ray`` package is one error line, exit 2.
:func:`executor_session` then starts or joins Ray once for the whole command (a cluster that
cannot be joined is reported there, still before any work) and stops it at the end.
"""

from __future__ import annotations

import contextlib
import dataclasses
import importlib.util
from argparse import Namespace
from collections.abc import Iterator

from planner.core.errors import InputError
from planner.core.model import Scene


def apply_executor(ns: Namespace, scene: Scene) -> Scene:
    """The scene with ``--executor`` / ``--ray-address`` applied (InputError on bad values)."""
    p = scene.planner
    executor, address = executor_choice(
        ns, executor=p.executor, address=p.ray_address, file=scene.path
    )
    planner = dataclasses.replace(p, executor=executor, ray_address=address)
    return dataclasses.replace(scene, planner=planner)


def executor_choice(ns: Namespace, *, executor: str, address: str, file: str) -> tuple[str, str]:
    """(executor, ray address) after the options: ``executor``/``address`` are the scene's
    (``file``); InputError on an address without Ray, a malformed one, or Ray missing.
    """
    given = getattr(ns, "executor", None)
    cli_address = getattr(ns, "ray_address", None)
    executor = given or executor
    if cli_address is not None:
        if executor != "ray":
            raise InputError(
                f'needs --executor ray (or [planner] executor = "ray"), got {cli_address!r}',
                field="--ray-address",
            )
        if not cli_address or any(c.isspace() for c in cli_address):
            raise InputError(f"must be host:port, got {cli_address!r}", field="--ray-address")
        address = cli_address
    if executor == "ray" and importlib.util.find_spec("ray") is None:
        where = {"field": "--executor"} if given else {"file": file, "field": "planner.executor"}
        raise InputError(
            "executor 'ray' needs the ray package: pip install 'parkrangers[ray]'", **where
        )
    return executor, address if executor == "ray" else ""


@contextlib.contextmanager
def executor_session(ns: Namespace, scene: Scene, *, workers: int) -> Iterator[None]:
    """Ray running for the body when the scene's executor is ``ray`` (nothing otherwise).

    Args:
        ns: the command line (to name ``--ray-address`` in an error when it came from there).
        scene: the scene after :func:`apply_executor`.
        workers: CPUs of a local Ray started here (0 = one per core).
    """
    if scene.planner.executor != "ray":
        yield
        return
    from planner.visibility.ray_pool import RayRuntime

    where = (
        {"field": "--ray-address"}
        if getattr(ns, "ray_address", None)
        else {"file": scene.path, "field": "planner.ray_address"}
    )
    with RayRuntime(address=scene.planner.ray_address, workers=workers, **where):
        yield
