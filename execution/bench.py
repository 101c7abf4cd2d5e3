"""``parkrangers bench``: the paper's Table 1, fast pipeline and paper-faithful one side by side.

Both start from the root and refine (the scenes set no ``base_depth``); the paper-faithful one
uses the paper's label tests, its encoding and its fixed plan length N = 10. ``--ablation``
adds rows that each switch one ingredient of the fast pipeline back (:data:`ABLATION`), so each
speed-up is attributed to its cause.

Each configuration runs in a fresh child process (spawned, so one run's caches and memory never
flatter the next), under a wall-clock cap; the child plans, validates the plan independently and
reports its figures and its own peak resident memory. Figures, not pass/fail: exit code 0.
"""

from __future__ import annotations

import dataclasses
import multiprocessing as mp
import os
import platform
import resource
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from execution.bench_config import (
    ABLATION,
    DEFAULT_SCENES,
    HARD_SCENES,
    PAPER_TABLE_1,
    PIPELINES,
    REFINE_SCENES,
)
from execution.bench_scale import (
    SCALE_TIME_LIMIT_S,
    check_scale_args,
    check_seconds,
    growth,
    memory_figures,
    plot_scale,
    scale_label,
    select_rows,
    stage_memory,
    with_team,
)
from execution.cliutil import check_output, info, write_json
from execution.executors import executor_choice
from planner.scene import load_scene, scene_from_dict
from planner.scene.generate import windfarm
from planner.solve import solve_scene


@dataclass(frozen=True, slots=True, kw_only=True)
class Job:
    label: str  # scene name as shown in the table
    scene_path: str  # "" for a generated scene
    generated: tuple[int, int, bool] | None  # (turbines, drones, team) for --scale
    pipeline: str  # a key of PIPELINES or ABLATION
    time_limit_s: float
    executor: tuple[str, str] | None = None  # (executor, ray address) from the command line


def _child(job: Job, conn: Any) -> None:
    """Runs in a spawned process: plan, validate, measure; send one dict back."""
    out: dict[str, Any] = {"scene": job.label, "pipeline": job.pipeline}
    try:
        if job.generated is not None:
            turbines, drones, team = job.generated
            out.update(turbines=turbines, drones=drones, team=team)
            doc = windfarm(n_turbines=turbines, n_drones=drones, seed=0)
            if team:
                doc["spec"]["formula"] = with_team(
                    doc["spec"]["formula"], [r["name"] for r in doc["robots"]]
                )
            scene = scene_from_dict(doc)
        else:
            scene = load_scene(job.scene_path)
        if job.executor is not None:
            scene = dataclasses.replace(
                scene,
                planner=dataclasses.replace(
                    scene.planner, executor=job.executor[0], ray_address=job.executor[1]
                ),
            )
        pipe = {**PIPELINES, **ABLATION}[job.pipeline]
        if pipe.fixed_n is not None:
            scene = dataclasses.replace(
                scene,
                spec=dataclasses.replace(scene.spec, horizon=pipe.fixed_n),
                planner=dataclasses.replace(scene.planner, fixed_horizon=True),
            )
        t0 = time.perf_counter()
        with stage_memory() as grown:
            result = solve_scene(
                scene,
                method=pipe.method,
                encoding=pipe.encoding,
                workers=None,
                time_limit_s=job.time_limit_s,
                ingredients=pipe.ingredients,
            )
        wall = time.perf_counter() - t0
        plan = result.to_json()
        out.update(
            status=plan["status"],
            stats=plan["stats"],
            wall_s=wall,
            plan_steps=(len(plan["cells"]) - 1) if plan.get("cells") else None,
            **memory_figures(grown),
        )
        if plan["status"] == "found":
            reasons, out["check_s"] = check_seconds(scene, plan)
            out["validated"] = not reasons
            out["validation_reasons"] = reasons[:3]
    except Exception as exc:  # reported in the table, never hidden
        out.update(status="error", error=f"{type(exc).__name__}: {exc}")
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    conn.send(out)
    conn.close()


def _run_job(job: Job) -> dict[str, Any]:
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(job, child), daemon=False)
    t0 = time.perf_counter()
    proc.start()
    child.close()
    # The solver honours time_limit_s; the hard cap only catches a run that ignores it.
    hard_cap = job.time_limit_s * 1.5 + 60.0
    row: dict[str, Any] | None = None
    if parent.poll(hard_cap):
        try:
            row = parent.recv()
        except EOFError:
            row = None
    proc.join(5.0)
    if proc.is_alive():
        proc.kill()
        proc.join()
    if row is None:
        row = {
            "scene": job.label,
            "pipeline": job.pipeline,
            "status": "killed",
            "wall_s": time.perf_counter() - t0,
        }
    row["time_limit_s"] = job.time_limit_s
    return row


def _total(row: dict[str, Any]) -> float | None:
    stats = row.get("stats") or {}
    return stats.get("total_s", row.get("wall_s"))


def _speedup(fast: dict[str, Any], paper: dict[str, Any]) -> tuple[float | None, bool]:
    """(speed-up of fast over paper, is_lower_bound)."""
    tf, tp = _total(fast), _total(paper)
    if fast.get("status") != "found" or not tf or tp is None:
        return None, False
    capped = paper.get("status") != "found"
    return tp / tf, capped


def _total_cell(row: dict[str, Any]) -> str:
    """Total seconds, or the cap for a run that hit it (its time is not a result)."""
    if row.get("status") in ("budget_exhausted", "killed") and row.get("time_limit_s"):
        return f"cap {row['time_limit_s']:.0f}"
    return _fmt(_total(row), ".2f")


def _ratio(row: dict[str, Any]) -> str:
    """Plan time over check time (finding a plan over verifying it)."""
    total, check = _total(row), row.get("check_s")
    return f"{total / check:.1f}" if total and check else "-"


def _fmt(v: Any, spec: str = "") -> str:
    if v is None:
        return "-"
    return format(v, spec) if spec else str(v)


def render_table(rows: list[dict[str, Any]]) -> str:
    """Plain-text table (stdout stays machine-friendly: one header, one row per run)."""
    head = (
        "scene",
        "pipeline",
        "status",
        "steps",
        "nodes",
        "in SMT",
        "label tests",
        "refine",
        "planning s",
        "total s",
        "peak MB",
        "valid",
        "speed-up",
        "plan/check",
    )
    lines = [head]
    by_scene: dict[str, dict[str, dict[str, Any]]] = {}
    for row in rows:
        by_scene.setdefault(row["scene"], {})[row["pipeline"]] = row
    for row in rows:
        st = row.get("stats") or {}
        speed = ""
        if row["pipeline"] == "fast" and "paper" in by_scene[row["scene"]]:
            s, lower = _speedup(row, by_scene[row["scene"]]["paper"])
            speed = "-" if s is None else (f">={s:.0f}x" if lower else f"{s:.0f}x")
        lines.append(
            (
                row["scene"],
                row["pipeline"],
                row.get("status", "?"),
                _fmt(row.get("plan_steps")),
                _fmt(st.get("nodes_processed")),
                _fmt(st.get("nodes_in_smt")),
                _fmt(st.get("label_tests")),
                _fmt(st.get("refinements")),
                _fmt(st.get("planning_s"), ".2f"),
                _total_cell(row),
                _fmt(row.get("peak_rss_mb"), ".0f"),
                ("yes" if row["validated"] else "NO") if row.get("validated") is not None else "-",
                speed,
                _ratio(row),
            )
        )
    for name, ref in PAPER_TABLE_1.items():
        if name in by_scene:
            lines.append(
                (
                    name,
                    "paper (published)",
                    "found",
                    str(ref["plan_steps"]),
                    str(ref["nodes_processed"]),
                    str(ref["nodes_in_smt"]),
                    "-",
                    "-",
                    f"{ref['planning_s']:.2f}",
                    f"{ref['total_s']:.2f}",
                    "-",
                    "-",
                    "",
                    "",
                )
            )
    widths = [max(len(str(line[i])) for line in lines) for i in range(len(head))]
    out = ["  ".join(str(c).ljust(w) for c, w in zip(line, widths)).rstrip() for line in lines]
    out.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(out)


def machine() -> dict[str, Any]:
    return {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cores": os.cpu_count(),
    }


def run(ns: Any) -> int:
    if ns.json_out:
        check_output(ns.json_out, field="--json")  # before hours of benchmarks
    check_scale_args(ns)
    jobs: list[Job] = []
    if ns.scale:
        cap = ns.row_time_limit if ns.row_time_limit is not None else SCALE_TIME_LIMIT_S
        for turbines, drones, team in select_rows(ns.scale_rows):
            jobs.append(
                Job(
                    label=scale_label(turbines, drones, team),
                    scene_path="",
                    generated=(turbines, drones, team),
                    pipeline="fast",
                    time_limit_s=cap,
                )
            )
    else:
        default = REFINE_SCENES if getattr(ns, "refine", False) else DEFAULT_SCENES + HARD_SCENES
        for path in ns.scenes or default:
            name = load_scene(path).name  # bad input fails here, before any work
            jobs.append(
                Job(
                    label=name,
                    scene_path=str(Path(path)),
                    generated=None,
                    pipeline="fast",
                    time_limit_s=ns.row_time_limit or 600.0,
                )
            )
            others = ["paper", *(ABLATION if getattr(ns, "ablation", False) else ())]
            jobs += [
                Job(
                    label=name,
                    scene_path=str(Path(path)),
                    generated=None,
                    pipeline=pipe,
                    time_limit_s=float(ns.paper_time_limit),
                )
                for pipe in others
            ]
    if getattr(ns, "executor", None) or getattr(ns, "ray_address", None):  # every row
        ex = executor_choice(ns, executor="local", address="", file="")
        jobs = [dataclasses.replace(j, executor=ex) for j in jobs]
    rows = []
    for i, job in enumerate(jobs, 1):
        info(f"bench [{i}/{len(jobs)}] {job.label} {job.pipeline} (cap {job.time_limit_s:.0f} s)")
        row = _run_job(job)
        info(
            f"bench [{i}/{len(jobs)}] {job.label} {job.pipeline}: {row.get('status')} "
            f"in {_total(row) or 0:.2f} s" + (f" ({row['error']})" if "error" in row else "")
        )
        rows.append(row)
    table = render_table(rows)
    print(table)
    fits = growth(rows) if ns.scale else {}
    if ns.scale:
        info("growth exponents against turbines (2 drones): " + ", ".join(
            f"{k} {v:.2f}" if v is not None else f"{k} -" for k, v in fits.items()))
    if ns.scale and getattr(ns, "plot", None):
        plot_scale(rows, ns.plot)
        info(f"wrote {ns.plot}")
    if ns.json_out:
        write_json(
            ns.json_out,
            {
                "format": "parkrangers-bench/1",
                "machine": machine(),
                "paper_table_1": PAPER_TABLE_1,
                "rows": rows,
                "table": table,
                **({"growth": fits} if fits else {}),
            },
        )
    sys.stdout.flush()
    return 0
