"""``parkrangers run SCENE``: plan (unless ``--plan``), fly in PyBullet, monitor, record.

Outputs (defaults under ``recordings/`` in the current directory, named after the scene):
``<name>.rrd`` (rerun recording), ``<name>.report.json`` (``parkrangers-run/1``), ``<name>.png``
(top-down and side picture) and, when the plan was computed here, ``<name>.plan.json``. Every
file is written atomically. stdout gets a short summary; progress goes to stderr.

The flight is closed-loop (:mod:`execution.closed_loop`: replan from the drones' positions
when a drone strays, a relied-upon atom disagrees or ``--add-obstacle`` changes the world);
``--no-replan`` flies the first plan whatever happens.

Exit codes: 0 when the spec is SATISFIED without collision; 1 when VIOLATED or INCONCLUSIVE,
after a collision, when no plan exists (at the start, or ``infeasible from tick T`` at a
replan), or when the ``--plan`` file fails validation (reasons
on stderr); 2 on bad input (scene, malformed plan file or a plan for another scene,
``--push``/``--wind``/``--add-obstacle`` syntax, an output path that cannot be written, ``--gui`` without a
display), checked before any planning or flying. The outputs are published together at the
end: when writing one fails, none is left behind. ``--json``: stdout gets one JSON object
(:func:`summary_json`) instead of the summary lines.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from execution.analysis import region_roles
from execution.cliutil import OutputSet, check_output, info
from execution.closed_loop import Executor
from execution.cmd_plan import plan_line, read_plan_file
from execution.executors import apply_executor, executor_session
from execution.faults import Push, parse_obstacle, parse_push
from execution.plot import plot_run, save_plot
from execution.progress import Progress
from execution.recording import record_run, recording_enabled
from execution.report import dumps_report, replan_line, summary_lines
from execution.rollout import FlightOptions, RolloutResult, rollout
from planner.core.errors import InputError
from planner.core.geometry import Box
from planner.core.model import Scene
from planner.ltl import Verdict, parse
from planner.replan import Replanner
from planner.scene import load_scene
from planner.solve import solve_scene
from planner.validate import validate_plan
from planner.world.shapes import build_solids

DEFAULT_DIR = Path("recordings")


@dataclass(slots=True, kw_only=True)
class RunRequest:
    """The validated options of one ``run``: faults, seed, GUI and the output paths."""

    pushes: list[Push]
    obstacles: list[tuple[int, Box]]
    replan: bool
    wind: float
    seed: int
    gui: bool
    given_plan: str | None
    paths: dict[str, Path] = field(default_factory=dict)
    json: bool = False


def run(ns: argparse.Namespace) -> int:
    """Run the ``run`` subcommand; returns the exit code (see the module docstring)."""
    scene = apply_executor(ns, load_scene(ns.scene))
    req = _request(ns, scene)
    t0 = time.perf_counter()
    replanner = Replanner(scene) if req.replan else None
    # one Ray (when the executor is ray) for the first planning and every replan in flight
    with executor_session(ns, scene, workers=scene.planner.workers):
        try:
            plan, plan_path = _get_plan(ns, scene, req, replanner=replanner)
            if plan is None:
                return 1
            plan_s = time.perf_counter() - t0
            res = _fly(scene, plan, req, replanner=replanner)
        finally:
            if replanner is not None:
                replanner.close()
    with OutputSet() as outs:
        if plan_path is None:  # planned here: keep the plan next to the report
            plan_path = req.paths["plan"]
            outs.write(plan_path, json.dumps(plan, indent=2) + "\n")
        written = _write_outputs(scene, plan, res, req=req, outs=outs)
        outs.commit()
    written = {"plan": str(plan_path), **written}
    _publish_all(req, plan_path)
    ok = res.run.verdict is Verdict.SATISFIED and not res.run.collisions
    if req.json:
        doc = summary_json(scene, res.report, written, exit_code=0 if ok else 1)
        print(json.dumps(doc, indent=2))
        return 0 if ok else 1
    print(f"scene: {scene.name}  ({ns.scene})")
    for line in summary_lines(res.report, files=written):
        print(line)
    what = "plan validation" if req.given_plan else "planning"
    print(f"{what}: {plan_s:.2f} s   total wall time: {time.perf_counter() - t0:.2f} s")
    return 0 if ok else 1


def summary_json(scene: Scene, rep: dict, files: dict[str, str], *, exit_code: int) -> dict:
    """``run --json``: the verdict, its tick and atoms, collisions, times and the files."""
    keys = ("verdict", "violation_tick", "violation_atoms", "collisions", "sim_time_s")
    doc = {"scene": scene.name, **{k: rep.get(k) for k in keys}}
    doc["max_cell_excursion_m"] = rep.get("max_cell_excursion_m")
    doc["stop_reason"] = rep.get("stop_reason")
    doc["replans"] = len(rep.get("replans", []))
    doc["files"] = {k: v.split("  (")[0] for k, v in files.items()}
    doc["exit_code"] = exit_code
    return doc


def _request(ns: argparse.Namespace, scene: Scene) -> RunRequest:
    """The run's options, checked before any planning or flying (InputError: exit 2)."""
    robots = [r.name for r in scene.robots]
    if getattr(ns, "gui", False) and sys.platform.startswith("linux"):
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise InputError("no display (DISPLAY is not set): run without --gui", field="--gui")
    pushes = [parse_push(t, dims=scene.dimensions, robots=robots) for t in (ns.push or [])]
    added = getattr(ns, "add_obstacle", None) or []
    obstacles = [parse_obstacle(t, dims=scene.dimensions, bounds=scene.bounds) for t in added]
    wind = float(getattr(ns, "wind", 0.0) or 0.0)
    if not math.isfinite(wind) or wind < 0:
        raise InputError(f"must be a finite number >= 0, got {wind}", field="--wind")
    req = RunRequest(
        pushes=pushes,
        obstacles=obstacles,
        replan=not getattr(ns, "no_replan", False),
        wind=wind,
        seed=int(getattr(ns, "seed", 0) or 0),
        gui=bool(getattr(ns, "gui", False)),
        given_plan=getattr(ns, "plan", None),
        paths=_outputs(ns, scene.name),
        json=bool(getattr(ns, "json", False)),
    )
    _check_outputs(req.paths, ns)
    if req.given_plan:
        read_plan_file(req.given_plan, scene)  # malformed or another scene's: exit 2 now
    return req


def _outputs(ns: argparse.Namespace, name: str) -> dict[str, Path]:
    def pick(value: str | None, suffix: str) -> Path:
        return Path(value) if value else DEFAULT_DIR / f"{name}{suffix}"

    report = pick(getattr(ns, "report", None), ".report.json")
    return {
        "recording": pick(getattr(ns, "record", None), ".rrd"),
        "report": report,
        "plot": pick(getattr(ns, "plot", None), ".png"),
        "plan": report.parent / f"{name}.plan.json",
    }


def _check_outputs(paths: dict[str, Path], ns: argparse.Namespace) -> None:
    """Every output path writable, before any work (InputError: exit 2)."""
    for opt, key, suffix in (
        ("--record", "recording", ".rrd"),
        ("--report", "report", ""),
        ("--plot", "plot", ".png"),
        ("--report", "plan", ""),  # the plan computed here goes next to the report
    ):
        p = paths[key]
        if key == "plan" and getattr(ns, "plan", None):
            continue
        if suffix and p.suffix.lower() != suffix:
            raise InputError(f"must end in {suffix}, got {str(p)!r}", field=opt)
        given = getattr(ns, {"recording": "record"}.get(key, key), None) and key != "plan"
        check_output(p, field=opt, make_parent=not given)


def _fly(
    scene: Scene, plan: dict, req: RunRequest, *, replanner: Replanner | None
) -> RolloutResult:
    """Fly the plan with progress on stderr (:mod:`execution.progress`: a bar of sim time on a
    terminal, else a line when the flight starts and one when it ends); in closed loop
    (:mod:`execution.closed_loop`) unless ``--no-replan`` (no ``replanner``).
    """
    with Progress() as prog:
        prog.stage(f"flying {len(scene.robots)} drone(s) through {len(plan['cells']) - 1} plan steps")

        def progress(t: float, total: float) -> None:
            prog.update(f"{t:.1f} / {total:.1f} s sim", completed=t, total=total)

        opts = FlightOptions(
            seed=req.seed, wind=req.wind, pushes=req.pushes, gui=req.gui, obstacles=req.obstacles
        )
        if replanner is None:
            res = rollout(scene, plan, options=opts, progress=progress)
        else:
            res = Executor(
                scene, plan, options=opts, replanner=replanner, progress=progress
            ).run()
        for r in res.report.get("replans", []):
            info(replan_line(r))
        prog.done(f"flown: {res.report['verdict']}, {res.report['sim_time_s']:.1f} s sim")
    return res


def _write_outputs(
    scene: Scene, plan: dict, res: RolloutResult, *, req: RunRequest, outs: OutputSet
) -> dict[str, str]:
    """Stage the report, the recording and the picture in ``outs``; returns what goes where."""
    rep, paths = res.report, req.paths
    outs.write(paths["report"], dumps_report(rep))
    written = {"report": str(paths["report"])}
    solids = build_solids(scene)
    roles = region_roles(parse(scene.spec.formula), [r.name for r in scene.regions])
    if recording_enabled() and record_run(
        outs.temp(paths["recording"]),
        scene,
        plan,
        report=rep,
        cells=res.trajectory.cells,
        reference=res.reference,
        attitudes=res.attitudes,
        world=res.world,
        solids=solids,
        roles=roles,
        versions=res.versions,
    ):
        written["recording"] = f"{paths['recording']}  (view: rerun {paths['recording']})"
    else:
        info("recording: skipped (RERUN=off in the environment)")
    save_plot(outs.temp(paths["plot"]), plot_run(scene, plan, rep, roles=roles, solids=solids))
    written["plot"] = str(paths["plot"])
    return written


def _publish_all(req: RunRequest, plan_path: Path) -> None:
    """Publish the outputs written here (the ``--plan`` file given is left alone)."""
    for key in ("report", "recording", "plot"):
        _publish(req.paths[key])
    if not req.given_plan:
        _publish(plan_path)


def _publish(path: Path) -> None:
    """Give a freshly written output the usual permissions (temporary files are 0600)."""
    if path.is_file() and path.stat().st_mode & 0o777 == 0o600:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(path, 0o666 & ~umask)


def _get_plan(
    ns: argparse.Namespace, scene: Scene, req: RunRequest, *, replanner: Replanner | None
) -> tuple[dict | None, Path | None]:
    """The plan dict (validated) and the file it came from; (None, None) when there is none."""
    given = req.given_plan
    if given:
        plan = read_plan_file(given, scene)  # PlanFileError (exit 2) when malformed
        reasons = validate_plan(scene, plan)
        if reasons:
            info(f"parkrangers: {given}: invalid plan for {scene.path or scene.name}:")
            for r in reasons:
                info(f"  {r}")
            return None, None
        return plan, Path(given)
    with Progress() as prog:
        prog.stage(f"planning {scene.name}")
        if replanner is None:
            result = solve_scene(scene, progress=prog.update)
        else:  # the same planning, keeping its lattice and labels for replanning
            replanner.progress = prog.update
            result = replanner.plan().result
            replanner.progress = None  # replans report through the run's own lines
        prog.done(plan_line(result))
    if not result.found:
        if req.json:
            doc = {"scene": scene.name, "verdict": "NO_PLAN", "status": str(result.status)}
            print(json.dumps({**doc, "exit_code": 1}, indent=2))
        else:
            print(f"scene: {scene.name}  ({ns.scene})")
            print(f"verdict: no plan ({result.status})")
        return None, None
    return result.to_json(), None
