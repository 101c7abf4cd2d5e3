"""``parkrangers bench --scale``: generated wind farms of 16 to 256 turbines and 2 to 16 drones.

Each row plans from the root in a fresh child process (``execution.bench``), validates the plan
and times that validation (``planner.validate.validate_plan``: what ``parkrangers check`` does
once it has read the scene and the plan file), so the table shows the cost of finding a plan
over the cost of verifying it. Memory is measured
per stage in the child: the growth of its peak resident set (``ru_maxrss``) while it built the
world and lattice, computed labels, and encoded and solved; label worker processes report
their own peak (``RUSAGE_CHILDREN``, after the pool is closed). ``--plot`` draws total time and
peak memory against turbines (log-log) with the fitted growth exponent.
"""

from __future__ import annotations

import math
import resource
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import Any

# (turbines, drones, team): team adds "G visible(buddy, buddy)" for consecutive drone pairs
SCALE_FAMILY = (
    (16, 2, False),
    (32, 2, False),
    (64, 2, False),
    (128, 2, False),
    (256, 2, False),
    (64, 8, False),
    (64, 8, True),
    (64, 16, False),
    (64, 16, True),
)
SCALE_TIME_LIMIT_S = 1800.0  # default per-row cap (the 256-turbine target is 30 min)
STAGES = ("lattice", "labels", "smt")


def scale_label(turbines: int, drones: int, team: bool) -> str:
    """The row's scene name: ``farm-64t-16d-team``."""
    return f"farm-{turbines}t-{drones}d" + ("-team" if team else "")


def select_rows(only: Sequence[str] | None) -> list[tuple[int, int, bool]]:
    """The family's rows whose label is in ``only`` (all rows when None or empty)."""
    rows = list(SCALE_FAMILY)
    if only:
        known = {scale_label(*r): r for r in rows}
        rows = [known[name] for name in only]
    return rows


def check_scale_args(ns: Any) -> None:
    """Bad ``--scale-rows`` / ``--row-time-limit`` / ``--plot`` fail here, before any work."""
    from execution.cliutil import check_output
    from planner.core.errors import InputError

    known = [scale_label(*r) for r in SCALE_FAMILY]
    for name in getattr(ns, "scale_rows", None) or ():
        if name not in known:
            raise InputError(
                f"unknown row {name!r}, expected one of {', '.join(known)}",
                field="--scale-rows",
            )
    limit = getattr(ns, "row_time_limit", None)
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        raise InputError(
            f"must be a positive number of seconds, got {limit}",
            field="--row-time-limit",
        )
    if getattr(ns, "plot", None):
        check_output(ns.plot, field="--plot")


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


@contextmanager
def stage_memory(cls: type | None = None) -> Iterator[dict[str, float]]:
    """Attribute the growth of this process's peak RSS to the planner's stages (MB).

    Wraps ``_Planner.__init__`` (world, lattice), ``_Planner.label`` (labels) and
    ``_Planner.smt`` (encoding and solving) for the duration; each stage's figure is the sum
    of the peak increases that happened inside it (the planner's code is not changed).
    ``cls`` replaces ``planner.solve._Planner`` (tests).
    """
    if cls is None:
        from planner import solve as solve_mod

        cls = solve_mod._Planner
    grown = dict.fromkeys(STAGES, 0.0)
    saved = {name: getattr(cls, name) for name in ("__init__", "label", "smt")}

    def wrap(fn: Callable[..., Any], stage: str) -> Callable[..., Any]:
        def inner(*args: Any, **kw: Any) -> Any:
            before = _rss_mb()
            try:
                return fn(*args, **kw)
            finally:
                grown[stage] += _rss_mb() - before

        return inner

    for name, stage in (("__init__", "lattice"), ("label", "labels"), ("smt", "smt")):
        setattr(cls, name, wrap(saved[name], stage))
    try:
        yield grown
    finally:
        for name, fn in saved.items():
            setattr(cls, name, fn)


def check_seconds(scene: Any, plan: dict[str, Any]) -> tuple[list[str], float]:
    """Validate ``plan`` as ``parkrangers check`` does; (reasons, seconds; the validator
    builds its own world, which is counted).
    """
    from planner.validate import validate_plan

    t = time.perf_counter()
    reasons = validate_plan(scene, plan)
    return reasons, time.perf_counter() - t


def memory_figures(grown: dict[str, float]) -> dict[str, float]:
    """Per-stage figures plus the label workers' peak (MB)."""
    out = {f"rss_{k}_mb": round(v, 1) for k, v in grown.items()}
    out["rss_workers_mb"] = round(
        resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0, 1
    )
    return out


def fit_exponent(xs: Sequence[float], ys: Sequence[float | None]) -> float | None:
    """Least-squares slope of log y against log x (None with fewer than two points)."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y and y > 0]
    if len(pts) < 2:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    if sxx == 0:
        return None
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx


def turbine_series(rows: Sequence[dict[str, Any]], drones: int = 2) -> list[dict[str, Any]]:
    """The rows without team constraints and with ``drones`` drones, by turbine count."""
    out = [r for r in rows if r.get("turbines") and r.get("drones") == drones and not r.get("team")]
    return sorted(out, key=lambda r: r["turbines"])


def growth(rows: Sequence[dict[str, Any]]) -> dict[str, float | None]:
    """Fitted exponents of total time and peak memory against turbines (found rows only)."""
    found = [r for r in turbine_series(rows) if r.get("status") == "found"]
    xs = [r["turbines"] for r in found]
    return {
        "time_exponent": fit_exponent(xs, [r["stats"]["total_s"] for r in found]),
        "memory_exponent": fit_exponent(xs, [r.get("peak_rss_mb") for r in found]),
    }


def plot_scale(rows: Sequence[dict[str, Any]], out: str) -> None:
    """Log-log PNG: total time (s) and peak memory (MB) against turbines, 2 drones."""
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    series = turbine_series(rows)
    fits = growth(rows)
    fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(10, 4))
    for ax, key, unit, fit in (
        (ax_t, "time", "total time, s", fits["time_exponent"]),
        (ax_m, "memory", "peak memory, MB", fits["memory_exponent"]),
    ):
        for capped in (False, True):
            pts = [r for r in series if (r.get("status") != "found") == capped]
            xs = [r["turbines"] for r in pts]
            if key == "time":
                ys = [r.get("time_limit_s") if capped else r["stats"]["total_s"] for r in pts]
            else:
                ys = [r.get("peak_rss_mb") for r in pts]
            if xs:
                ax.loglog(
                    xs,
                    ys,
                    "x" if capped else "o-",
                    label="no plan within the cap (drawn at the cap)" if capped else "found",
                )
        ticks = sorted({r["turbines"] for r in series})
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("turbines (2 drones, from the root, validated)")
        ax.set_ylabel(unit)
        title = (
            f"growth exponent {fit:.2f} (fit: found rows)"
            if fit is not None
            else "growth exponent: -"
        )
        ax.set_title(title)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)


def with_team(formula: str, robots: list[str]) -> str:
    """``formula & G (visible(r0, r1) & visible(r2, r3) & ...)``: buddies keep line of sight."""
    pairs = [f"visible({a}, {b})" for a, b in zip(robots[0::2], robots[1::2])]
    return f"({formula}) & G ({' & '.join(pairs)})" if pairs else formula
