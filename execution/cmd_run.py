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
from dataclasses import dataclass, field
from pathlib import Path

from execution.analysis import region_roles
from execution.cliutil import info, stderr_is_tty, write_atomic, write_json
from execution.cmd_plan import read_plan_file
from execution.faults import Push, parse_push
from execution.plot import plot_run, save_plot
from execution.recording import record_run
from execution.report import dumps_report, summary_lines
from execution.rollout import RolloutResult, rollout
from planner.core.errors import InputError
from planner.core.model import Scene
from planner.ltl import Verdict, parse
from planner.scene import load_scene
from planner.solve import solve_scene
from planner.validate import validate_plan
from planner.world.shapes import build_solids

DEFAULT_DIR = Path("recordings")


@dataclass(slots=True, kw_only=True)
class RunRequest:
    """The validated options of one ``run``: faults, seed, GUI and the output paths."""

    pushes: list[Push]
    wind: float
    seed: int
    gui: bool
    given_plan: str | None
    paths: dict[str, Path] = field(default_factory=dict)


def run(ns: argparse.Namespace) -> int:
    """Run the ``run`` subcommand; returns the exit code (see the module docstring)."""
    scene = load_scene(ns.scene)
    req = _request(ns, scene)
    t0 = time.perf_counter()
    plan, plan_path = _get_plan(ns, scene)
    if plan is None:
        return 1
    plan_s = time.perf_counter() - t0
    if plan_path is None:  # planned here: keep the plan next to the report
        plan_path = req.paths["report"].parent / f"{scene.name}.plan.json"
        write_json(plan_path, plan)
    res = _fly(scene, plan, req)
    written = {"plan": str(plan_path), **_write_outputs(scene, plan, res, req=req)}
    _publish_all(req, plan_path)
    print(f"scene: {scene.name}  ({ns.scene})")
    for line in summary_lines(res.report, files=written):
        print(line)
    what = "plan validation" if req.given_plan else "planning"
    print(f"{what}: {plan_s:.2f} s   total wall time: {time.perf_counter() - t0:.2f} s")
    ok = res.run.verdict is Verdict.SATISFIED and not res.run.collisions
    return 0 if ok else 1


def _request(ns: argparse.Namespace, scene: Scene) -> RunRequest:
    """The run's options, checked before any planning or flying (InputError: exit 2)."""
    robots = [r.name for r in scene.robots]
    pushes = [parse_push(t, dims=scene.dimensions, robots=robots) for t in (ns.push or [])]
    wind = float(getattr(ns, "wind", 0.0) or 0.0)
    if not math.isfinite(wind) or wind < 0:
        raise InputError(f"must be a finite number >= 0, got {wind}", field="--wind")
    req = RunRequest(
        pushes=pushes,
        wind=wind,
        seed=int(getattr(ns, "seed", 0) or 0),
        gui=bool(getattr(ns, "gui", False)),
        given_plan=getattr(ns, "plan", None),
        paths=_outputs(ns, scene.name),
    )
    _check_outputs(req.paths)
    return req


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


def _fly(scene: Scene, plan: dict, req: RunRequest) -> RolloutResult:
    """Fly the plan with progress on stderr (a counter on a terminal, a line every 10 s else)."""
    last = [0.0]

    def progress(t: float, total: float) -> None:
        now = time.perf_counter()
        if stderr_is_tty():
            print(f"\rflying: {t:6.1f} / {total:.1f} s sim", end="", file=sys.stderr, flush=True)
        elif now - last[0] > 10.0:
            info(f"flying: {t:.1f} / {total:.1f} s sim")
            last[0] = now

    info(f"flying {len(scene.robots)} drone(s) through {len(plan['cells']) - 1} plan steps")
    res = rollout(
        scene, plan, seed=req.seed, wind=req.wind, pushes=req.pushes, gui=req.gui, progress=progress
    )
    if stderr_is_tty():
        print(file=sys.stderr)
    return res


def _write_outputs(
    scene: Scene, plan: dict, res: RolloutResult, *, req: RunRequest
) -> dict[str, str]:
    """Write the report, the recording and the picture; returns what was written where."""
    rep, paths = res.report, req.paths
    write_atomic(paths["report"], dumps_report(rep))
    written = {"report": str(paths["report"])}
    solids = build_solids(scene)
    roles = region_roles(parse(scene.spec.formula), [r.name for r in scene.regions])
    if record_run(
        paths["recording"],
        scene,
        plan,
        report=rep,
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


def _get_plan(ns: argparse.Namespace, scene: Scene) -> tuple[dict | None, Path | None]:
    """The plan dict (validated) and the file it came from; (None, None) when there is none."""
    given = getattr(ns, "plan", None)
    if given:
        plan = read_plan_file(given)  # PlanFileError (exit 2) when malformed
        reasons = validate_plan(scene, plan)
        if reasons:
            info(f"parkrangers: {given}: invalid plan for {scene.path or scene.name}:")
            for r in reasons:
                info(f"  {r}")
            return None, None
        return plan, Path(given)
    info(f"planning {scene.name} ...")
    result = solve_scene(scene, progress=info)
    if not result.found:
        info(f"no plan: {result.status} ({result.reason})")
        print(f"scene: {scene.name}  ({ns.scene})")
        print(f"verdict: no plan ({result.status})")
        return None, None
    s = result.stats
    assert s is not None  # solve_scene always reports its stats
    info(
        f"plan: {result.horizon} steps, {s.nodes_processed} nodes, "
        f"{s.refinements} refinements, {s.total_s:.2f} s"
    )
    return result.to_json(), None
