"""Labels as Ray tasks: the interface and the labels of :class:`planner.visibility.pool.LabelPool`.

Imported only for ``executor = "ray"`` (:func:`planner.visibility.executor.open_pool`), so Ray
is needed only then. What crosses the wire: the scene (frozen dataclasses and arrays), put
into the object store once per pool (``ray.put``); per task, one batch of box pairs
(:func:`planner.visibility.pool.batches`) and the method, seed and budget; back, that batch's
labels. Each worker process builds ``World(scene)`` once, on its first batch of a pool, and
keeps it for the next ones (FCL and embree objects do not pickle; the Context of the visibility
tests lives in that World).

A task whose worker process or node is lost is run again (``max_retries``, default
:data:`MAX_RETRIES`; the labels are deterministic, so a re-run returns the same ones). A batch
still lost after that raises :class:`planner.core.errors.ExecutorError`: no label is ever made
up for it. An exception inside the labelling itself is not retried (it would recur) and
propagates as it does from the local pool.

:class:`RayRuntime` starts or joins Ray: ``address`` (or ``RAY_ADDRESS``) joins that cluster;
with neither, a private local Ray is started with ``num_cpus`` = workers, no dashboard, worker
output not forwarded, every file (sessions, logs, sockets, its token) under one fresh temporary
folder that is removed when it stops.
"""

from __future__ import annotations

import contextlib
import os
import secrets
import shutil
import tempfile
from collections.abc import Sequence
from functools import cache
from typing import Any

from planner.core.errors import ExecutorError, InputError
from planner.core.geometry import Box
from planner.core.model import Scene
from planner.visibility.labelling import label_pair
from planner.visibility.labels import Label
from planner.visibility.pool import batches, resolve_workers
from planner.world import World

MAX_RETRIES = 3  # runs of a lost task after the first
TOKEN_ENV = "RAY_AUTH_TOKEN_PATH"  # where a local Ray finds its token (else ~/.ray/auth_token)

# In a Ray worker process: the World of the last scene object it labelled for (key: the
# object's id). One entry: a worker serves one pool at a time, and a World can be large.
_WORLDS: dict[str, World] = {}


@cache
def _token() -> str:
    """This process's token for the local Rays it starts: Ray keeps the first token it reads
    for the life of the process, so a second local Ray must be given the same one.
    """
    return secrets.token_hex(32)


def import_ray(field: str = "planner.executor") -> Any:
    """The ``ray`` module, or one clear :class:`InputError` naming ``field`` when missing."""
    try:
        import ray
    except ImportError:
        raise InputError(
            "executor 'ray' needs the ray package: pip install 'parkrangers[ray]'", field=field
        ) from None
    return ray


class RayRuntime:
    """Ray in this process for as long as it is needed (use as a context manager).

    If Ray is already initialised here (by the caller, or by an outer ``RayRuntime``), it is
    used as it is and left running. Else ``address`` (or the ``RAY_ADDRESS`` variable) is
    joined, or a local Ray is started; :meth:`close` disconnects from, or stops, what this
    object started.

    Args:
        address: ``host:port`` of a running cluster's head (``ray start --head``); "" = none.
        workers: CPUs of a local Ray started here (0 = one per core).
        file, field: the scene file and field (or the option) to name in an error.
    """

    def __init__(
        self,
        *,
        address: str = "",
        workers: int = 0,
        file: str = "",
        field: str = "planner.ray_address",
    ) -> None:
        self.ray = import_ray()
        self.started = False
        self._tmp: str | None = None
        self._token_env: str | None = None
        if self.ray.is_initialized():
            return
        address = address or os.environ.get("RAY_ADDRESS", "")
        if address:
            self._join(address, file=file, field=field)
        else:
            self._start_local(resolve_workers(workers))
        self.started = True
        self._errors_to_stderr()

    def _join(self, address: str, *, file: str, field: str) -> None:
        try:
            self.ray.init(address=address, log_to_driver=False, logging_level="warning")
        except (ConnectionError, ValueError, RuntimeError, self.ray.exceptions.RayError) as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise InputError(
                f"cannot join the Ray cluster at {address}: {first}", file=file, field=field
            ) from None

    def _start_local(self, cpus: int) -> None:
        self._tmp = tempfile.mkdtemp(prefix="parkrangers-ray-")  # short: sockets live inside
        token = os.path.join(self._tmp, "auth_token")
        fd = os.open(token, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as fh:
            fh.write(_token())
        self._token_env = os.environ.get(TOKEN_ENV)
        os.environ[TOKEN_ENV] = token
        try:
            self.ray.init(
                address="local",
                num_cpus=cpus,
                include_dashboard=False,
                log_to_driver=False,
                logging_level="warning",
                _temp_dir=self._tmp,
                _node_ip_address="127.0.0.1",
            )
        except BaseException:
            self._cleanup()
            raise

    def _errors_to_stderr(self) -> None:
        """Ray prints its raylet's messages (a worker lost, a task retried) on the driver's
        stdout, from a background thread; stdout carries results here (a plan, labels), so
        they go to stderr instead (worker output itself is not forwarded at all).
        """
        mod: Any = getattr(getattr(self.ray, "_private", None), "worker", None)
        emit = getattr(mod, "print_to_stdstream", None)
        if emit is None or getattr(emit, "to_stderr", False):
            return  # another Ray version: its messages stay where it puts them

        def to_stderr(data: dict, *args: Any, **kw: Any) -> Any:
            return emit({**data, "is_err": True}, *args, **kw)

        to_stderr.to_stderr = True  # type: ignore[attr-defined]
        mod.print_to_stdstream = to_stderr

    def cpus(self) -> int:
        """CPUs of the cluster (every node), at least 1."""
        return max(1, int(self.ray.cluster_resources().get("CPU", 1)))

    def close(self) -> None:
        if self.started:
            self.started = False
            self.ray.shutdown()
            self._cleanup()

    def _cleanup(self) -> None:
        if self._tmp is not None:
            if self._token_env is None:
                os.environ.pop(TOKEN_ENV, None)
            else:
                os.environ[TOKEN_ENV] = self._token_env
            shutil.rmtree(self._tmp, ignore_errors=True)
            self._tmp = None

    def __enter__(self) -> RayRuntime:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _label_batch(key: str, boxed: list, job: tuple, *, fault: str | None) -> list[Label]:
    """One Ray task: label a batch on this worker's World of the scene ``boxed[0]``.

    ``boxed`` holds the scene's object reference inside a list so that Ray passes the
    reference rather than the scene: it is fetched only by a worker without that World yet.
    ``fault`` (tests): a file name; the first task to find it missing creates it and ends its
    worker process abruptly, as a lost node would.
    """
    world = _WORLDS.get(key)
    if world is None:
        scene = import_ray().get(boxed[0])
        _WORLDS.clear()
        world = _WORLDS[key] = World(scene)
    if fault is not None:
        try:
            os.close(os.open(fault, os.O_WRONLY | os.O_CREAT | os.O_EXCL))
        except FileExistsError:
            pass
        else:
            os._exit(17)
    chunk, method, seed, budget = job
    return [label_pair(world, a, b, method=method, seed=seed, budget=budget) for a, b in chunk]


class RayLabelPool:
    """Labels over Ray tasks for one scene: :class:`~planner.visibility.pool.LabelPool`'s
    interface and results (use as a context manager).

    Args:
        scene: the scene; put into Ray's object store once.
        workers: CPUs of a local Ray started here (0 = one per core); ignored when joining.
        method, seed, budget: as for ``label_pair``.
        address: cluster to join ("" = ``RAY_ADDRESS`` or a local Ray; see :class:`RayRuntime`).
        max_retries: runs of a lost task after the first.
        fault: tests only; see :func:`_label_batch`.

    >>> # with RayLabelPool(world.scene, workers=2) as pool: labels = pool.map(pairs)
    """

    def __init__(
        self,
        scene: Scene,
        *,
        workers: int = 0,
        method: str = "fast",
        seed: int = 0,
        budget: int = 64,
        address: str = "",
        max_retries: int = MAX_RETRIES,
        fault: str | None = None,
    ) -> None:
        self.method, self.seed, self.budget = method, seed, budget
        self.max_retries, self._fault = max_retries, fault
        self._runtime = RayRuntime(address=address, workers=workers)
        ray = self._runtime.ray
        try:
            self.workers = self._runtime.cpus()
            self._scene = ray.put(scene)
        except BaseException:
            self._runtime.close()
            raise
        self._task = ray.remote(num_cpus=1, max_retries=max_retries, retry_exceptions=False)(
            _label_batch
        )

    def map(self, pairs: Sequence[tuple[Box, Box]]) -> list[Label]:
        pairs = list(pairs)
        if not pairs:
            return []
        ray = self._runtime.ray
        chunks = batches(pairs, self.workers)
        job = (self.method, self.seed, self.budget)
        key, boxed = self._scene.hex(), [self._scene]
        refs = [self._task.remote(key, boxed, (chunk, *job), fault=self._fault) for chunk in chunks]
        try:
            results = ray.get(refs)
        except ray.exceptions.RayTaskError:
            raise  # the labelling itself failed: as from the local pool
        except ray.exceptions.RayError as exc:
            for ref in refs:  # the rest of this map is abandoned: free the cluster
                with contextlib.suppress(Exception):
                    ray.cancel(ref, force=True)
            raise ExecutorError(
                f"ray: a batch of labels was lost after {self.max_retries} retries "
                f"({type(exc).__name__}); no label was taken from it"
            ) from exc
        out: list[Label] = []
        for chunk, labels in zip(chunks, results, strict=True):
            if len(labels) != len(chunk) or not all(isinstance(x, Label) for x in labels):
                raise ExecutorError(f"ray: a batch of {len(chunk)} pairs came back malformed")
            out.extend(labels)
        return out

    def close(self) -> None:
        self._runtime.close()

    def __enter__(self) -> RayLabelPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
