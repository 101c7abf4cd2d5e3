"""``parkrangers run SCENE``: plan (unless ``--plan``), fly in PyBullet, monitor, record.

Outputs (defaults under ``recordings/`` in the current directory, named after the scene):
``<name>.rrd`` (rerun recording), ``<name>.report.json`` (``parkrangers-run/1``), ``<name>.png``
(top-down and side picture) and, when the plan was computed here, ``<name>.plan.json``. Every
file is written atomically. stdout gets a short summary; progress goes to stderr.

Exit codes: 0 when the spec is SATISFIED without collision; 1 when VIOLATED or INCONCLUSIVE,
after a collision, when no plan exists, or when the ``--plan`` file fails validation (reasons
on stderr); 2 on bad input (scene, malformed plan file, ``--push``/``--wind`` syntax).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

from execution.cliutil import info, stderr_is_tty, write_atomic, write_json
from execution.report import dumps_report
from planner.core.errors import InputError
from planner.scene import load_scene

DEFAULT_DIR = Path("recordings")


def _outputs(ns: argparse.Namespace, name: str) -> dict[str, Path]:
    def pick(value: str | None, suffix: str) -> Path:
        return Path(value) if value else DEFAULT_DIR / f"{name}{suffix}"

    return {
        "recording": pick(getattr(ns, "record", None), ".rrd"),
        "report": pick(getattr(ns, "report", None), ".report.json"),
        "plot": pick(getattr(ns, "plot", None), ".png"),
    }


def _check_outputs(paths: dict[str, Path]) -> None:
    for opt, key, suffix in (
        ("--record", "recording", ".rrd"),
        ("--report", "report", ""),
        ("--plot", "plot", ".png"),
    ):
        p = paths[key]
        if p.exists() and p.is_dir():
            raise InputError(f"is a directory, got {str(p)!r}", field=opt)
        if suffix and p.suffix.lower() != suffix:
            raise InputError(f"must end in {suffix}, got {str(p)!r}", field=opt)


def run(ns: argparse.Namespace) -> int:
    """Run the ``run`` subcommand; returns the exit code (see the module docstring)."""
    from execution.rollout import parse_push

    scene = load_scene(ns.scene)
    robots = [r.name for r in scene.robots]
    pushes = [parse_push(t, dims=scene.dimensions, robots=robots) for t in (ns.push or [])]
    wind = float(getattr(ns, "wind", 0.0) or 0.0)
    if not math.isfinite(wind) or wind < 0:
        raise InputError(f"must be a finite number >= 0, got {wind}", field="--wind")
    seed = int(getattr(ns, "seed", 0) or 0)
    paths = _outputs(ns, scene.name)
    _check_outputs(paths)

    t0 = time.perf_counter()
    given = getattr(ns, "plan", None)
    plan, plan_path = _get_plan(ns, scene)
    if plan is None:
        return 1
    plan_s = time.perf_counter() - t0
    if plan_path is None:  # planned here: keep the plan next to the report
        plan_path = paths["report"].parent / f"{scene.name}.plan.json"
        write_json(plan_path, plan)

    from execution.rollout import rollout

    last = [0.0]

    def progress(t: float, total: float) -> None:
        now = time.perf_counter()
        if stderr_is_tty():
            print(f"\rflying: {t:6.1f} / {total:.1f} s sim", end="", file=sys.stderr, flush=True)
        elif now - last[0] > 10.0:
            info(f"flying: {t:.1f} / {total:.1f} s sim")
            last[0] = now

    info(f"flying {len(robots)} drone(s) through {len(plan['cells']) - 1} plan steps")
    res = rollout(
        scene,
        plan,
        seed=seed,
        wind=wind,
        pushes=pushes,
        gui=bool(getattr(ns, "gui", False)),
        progress=progress,
    )
    if stderr_is_tty():
        print(file=sys.stderr)
    rep = res.report
    write_atomic(paths["report"], dumps_report(rep))
    written = {"plan": str(plan_path), "report": str(paths["report"])}

    from execution.plot import plot_run, save_plot
    from execution.recording import record_run
    from execution.report import region_roles, summary_lines
    from planner.ltl import parse
    from planner.world.shapes import build_solids

    solids = build_solids(scene)
    roles = region_roles(parse(scene.spec.formula), [r.name for r in scene.regions])
    if record_run(
        paths["recording"],
        scene,
        plan,
        rep,
        cells=res.trajectory.cells,
        reference=res.reference,
        attitudes=res.attitudes,
        world=res.world,
        solids=solids,
        roles=roles,
    ):
        written["recording"] = f"{paths['recording']}  (view: rerun {paths['recording']})"
    else:
        info("recording: skipped (RERUN=off in the environment)")
    save_plot(paths["plot"], plot_run(scene, plan, rep, roles=roles, solids=solids))
    written["plot"] = str(paths["plot"])

    for p in [paths["report"], paths["recording"], paths["plot"]] + ([] if given else [plan_path]):
        _publish(p)
    print(f"scene: {scene.name}  ({ns.scene})")
    for line in summary_lines(rep, files=written):
        print(line)
    what = "plan validation" if given else "planning"
    print(f"{what}: {plan_s:.2f} s   total wall time: {time.perf_counter() - t0:.2f} s")
    ok = rep["verdict"] == "SATISFIED" and not rep["collisions"]
    return 0 if ok else 1


def _publish(path: Path) -> None:
    """Give a freshly written output the usual permissions (temporary files are 0600)."""
    if path.is_file() and path.stat().st_mode & 0o777 == 0o600:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(path, 0o666 & ~umask)


def _get_plan(ns: argparse.Namespace, scene) -> tuple[dict | None, Path | None]:
    """The plan dict (validated) and the file it came from; (None, None) when there is none."""
    given = getattr(ns, "plan", None)
    if given:
        from execution.cmd_plan import read_plan_file
        from planner.validate import validate_plan

        plan = read_plan_file(given)  # PlanFileError (exit 2) when malformed
        reasons = validate_plan(scene, plan)
        if reasons:
            info(f"parkrangers: {given}: invalid plan for {scene.path or scene.name}:")
            for r in reasons:
                info(f"  {r}")
            return None, None
        return plan, Path(given)
    from planner.solve import solve_scene

    info(f"planning {scene.name} ...")
    result = solve_scene(scene, progress=info)
    if not result.found:
        info(f"no plan: {result.status} ({result.reason})")
        print(f"scene: {scene.name}  ({ns.scene})")
        print(f"verdict: no plan ({result.status})")
        return None, None
    s = result.stats
    info(
        f"plan: {result.horizon} steps, {s.get('nodes_processed')} nodes, "
        f"{s.get('refinements')} refinements, {s.get('total_s', 0.0):.2f} s"
    )
    return result.to_json(), None
