"""``parkrangers label SCENE --pairs PAIRS.json [--out LABELS.json] [--method] [--workers]
[--executor] [--ray-address]``.

PAIRS.json: ``[{"a": {"min": [...], "max": [...]}, "b": {...}}, ...]`` in scene dimensions.
LABELS.json: the same entries, each with ``status``, ``proof`` and, for PARTIAL,
``free_segment`` and ``blocked_segment``. Written atomically; printed on stdout without --out.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from execution.cliutil import check_output, read_json, write_json
from execution.executors import apply_executor, executor_session
from execution.progress import Progress
from planner.core.errors import InputError, PlanFileError
from planner.core.geometry import Box
from planner.scene import load_scene
from planner.visibility import label_pairs
from planner.world import World


def _vector(v: Any, dims: int, *, file: str, field: str) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != dims:
        raise PlanFileError(
            f"expected a list of {dims} numbers, got {json.dumps(v)}", file=file, field=field
        )
    out = []
    for x in v:
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise PlanFileError(
                f"expected a finite number, got {json.dumps(x)}", file=file, field=field
            )
        out.append(float(x))
    return tuple(out)


def _box(v: Any, dims: int, *, file: str, field: str) -> Box:
    if not isinstance(v, dict):
        raise PlanFileError(
            f"expected an object with min and max, got {json.dumps(v)}", file=file, field=field
        )
    extra = sorted(set(v) - {"min", "max"})
    if extra:
        raise PlanFileError(f"unknown field {extra[0]!r}", file=file, field=f"{field}.{extra[0]}")
    for key in ("min", "max"):
        if key not in v:
            raise PlanFileError("missing", file=file, field=f"{field}.{key}")
    lo = _vector(v["min"], dims, file=file, field=f"{field}.min")
    hi = _vector(v["max"], dims, file=file, field=f"{field}.max")
    if any(a > b for a, b in zip(lo, hi)):
        raise PlanFileError(
            f"must not exceed max {list(hi)}, got {list(lo)}", file=file, field=f"{field}.min"
        )
    return Box(lo, hi)


def read_pairs(path: str | Path, dims: int) -> tuple[list[dict], list[tuple[Box, Box]]]:
    """Parse and validate a pairs file.

    Returns:
        (the raw entries, the box pairs).

    Raises:
        PlanFileError: with the file and the field path, e.g. ``[3].a.min``.
    """
    file = str(path)
    data = read_json(path)
    if not isinstance(data, list):
        raise PlanFileError(f"expected a list of pairs, got {type(data).__name__}", file=file)
    pairs = []
    for i, entry in enumerate(data):
        if not isinstance(entry, dict):
            raise PlanFileError(
                f"expected an object with a and b, got {json.dumps(entry)}",
                file=file,
                field=f"[{i}]",
            )
        for key in ("a", "b"):
            if key not in entry:
                raise PlanFileError("missing", file=file, field=f"[{i}].{key}")
        pairs.append(
            (
                _box(entry["a"], dims, file=file, field=f"[{i}].a"),
                _box(entry["b"], dims, file=file, field=f"[{i}].b"),
            )
        )
    return data, pairs


def run(ns: argparse.Namespace) -> int:
    """Label the pairs; 0 on success (bad input raises an InputError: exit 2 in the CLI)."""
    if ns.out:
        check_output(ns.out, field="--out")
    scene = apply_executor(ns, load_scene(ns.scene))
    entries, pairs = read_pairs(ns.pairs, scene.dimensions)
    method = ns.method or scene.planner.method
    workers = scene.planner.workers if getattr(ns, "workers", None) is None else ns.workers
    if workers < 0:
        raise InputError(f"must be >= 0, got {workers}", field="--workers")
    t0 = time.perf_counter()
    prog = Progress()
    prog.stage(f"labelling {len(pairs)} pairs ({method})")
    with executor_session(ns, scene, workers=workers):
        labels = label_pairs(World(scene), pairs, method=method, workers=workers)
    out = []
    for entry, lab in zip(entries, labels):
        item = {"a": entry["a"], "b": entry["b"]}
        item.update(lab.to_json())
        out.append(item)
    counts: dict[str, int] = {}
    for lab in labels:
        counts[lab.status.value] = counts.get(lab.status.value, 0) + 1
    summary = ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    prog.done(
        f"labelled {len(labels)} pairs ({method}) in {time.perf_counter() - t0:.2f} s: {summary}"
    )
    if ns.out:
        write_json(ns.out, out)
    else:
        sys.stdout.write(json.dumps(out, indent=2) + "\n")
    return 0
