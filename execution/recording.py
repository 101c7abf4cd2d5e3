"""The rerun recording of a run (the package's only rerun importer).

One explicit ``rr.RecordingStream`` saved to an ``.rrd`` file (open it with ``rerun FILE``).
Entity tree (2D scenes are lifted to 3D: cells to z in [0, 1], drones at z = 0.5):

| entity | what | timeline |
|---|---|---|
| ``world/obstacles/<i>`` | ``Mesh3D`` of every obstacle solid (terrain coloured by height) | static |
| ``world/regions/<name>`` | ``Boxes3D``: red "avoid" (only in negative literals), green "target" (only positive), orange both, blue neither | static |
| ``world/plan/path/<robot>`` | ``LineStrips3D`` of the reference path | static |
| ``world/plan/cells`` | ``Boxes3D`` of every robot's planned cell at plan step k | ``step`` |
| ``world/drones/<robot>`` | ``Transform3D`` (position, attitude) per tick; child ``body`` a point | ``sim_time`` |
| ``world/drones/<robot>/..``, ``world/trails/<robot>`` | ``LineStrips3D`` flown so far (decimated) | ``sim_time`` |
| ``world/sight/<robot>`` | ``LineStrips3D`` lines of sight to the targets' corners and centres, green free / red blocked, every 12 ticks | ``sim_time`` |
| ``atoms/<atom>`` | ``Scalars``: 1 true, 0 false, 0.5 neither | ``sim_time`` |
| ``status/plan_step``, ``status/excursion_m`` | ``Scalars`` | ``sim_time`` |
| ``log/certificate`` | ``TextLog`` of every certificate label | ``step`` |
| ``log/events`` | ``TextLog``: steps reached, pushes, collisions, the verdict | ``sim_time`` |

Replanned plan versions, added boxes and replans: :mod:`execution.recording_replans`.
The blueprint lays out the 3D view, the atom and status series and the log. Logging happens
after the run, from the report, so neither ``planner`` nor ``envs`` ever logs. ``RERUN=off``
in the environment disables rerun: :func:`record_run` then writes nothing and returns False.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from execution.recording_replans import log_replans
from planner.core.geometry import Box, lift_points
from planner.scene import Scene
from planner.world.shapes import build_solids

ROLE_RGB = {
    "avoid": (214, 39, 40),
    "target": (44, 160, 44),
    "mixed": (255, 127, 14),
    "other": (31, 119, 180),
}
ROBOT_RGB = ((31, 119, 180), (148, 103, 189), (140, 86, 75), (227, 119, 194), (23, 190, 207))
FREE_RGB, BLOCKED_RGB = (60, 200, 80), (220, 50, 50)
OBSTACLE_RGB = (150, 150, 150)


def _esc(name: str) -> str:
    return rr.escape_entity_path_part(name)


def _robot_rgb(i: int) -> tuple[int, int, int]:
    return ROBOT_RGB[i % len(ROBOT_RGB)]


def _lift(points) -> np.ndarray:
    return lift_points(np.asarray(points, dtype=np.float64))


def blueprint() -> rrb.Blueprint:
    """3D scene on the left; atom series, status series and the event log on the right."""
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="scene"),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    origin="/atoms",
                    name="atoms (1 true, 0 false, 0.5 neither)",
                    axis_y=rrb.ScalarAxis(range=(-0.1, 1.1)),
                ),
                rrb.TimeSeriesView(origin="/status", name="plan step, excursion (m)"),
                rrb.TextLogView(origin="/log", name="log"),
                row_shares=[2, 1, 2],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(state="expanded"),
        collapse_panels=False,
    )


def _vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(norm > 0, norm, 1.0)


def log_scene(rec: rr.RecordingStream, scene: Scene, *, solids, roles: Mapping[str, str]) -> None:
    """Static scene: obstacle meshes, regions coloured by role, world axes."""
    rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for s in solids:
        v = np.asarray(s.vertices, dtype=np.float64)
        f = np.asarray(s.faces, dtype=np.int64)
        if s.kind == "heightmap":
            z = v[:, 2]
            top = np.clip((z - z.min()) / max(float(np.ptp(z)), 1e-9), 0, 1)
            colours = np.column_stack([90 + 100 * top, 120 + 60 * top, 60 + 40 * top]).astype(
                np.uint8
            )
            mesh = rr.Mesh3D(
                vertex_positions=v,
                triangle_indices=f,
                vertex_normals=_vertex_normals(v, f),
                vertex_colors=colours,
            )
        else:
            mesh = rr.Mesh3D(
                vertex_positions=v,
                triangle_indices=f,
                vertex_normals=_vertex_normals(v, f),
                albedo_factor=OBSTACLE_RGB,
            )
        rec.log(f"world/obstacles/{s.index}", mesh, static=True)
    for reg in scene.regions:
        b = reg.box.lifted()
        role = roles.get(reg.name, "other")
        rec.log(
            f"world/regions/{_esc(reg.name)}",
            rr.Boxes3D(
                mins=[b.lo],
                sizes=[b.size],
                colors=[ROLE_RGB[role]],
                labels=[f"{reg.name} ({role})"],
                fill_mode=rr.components.FillMode.TransparentFillMajorWireframe,
            ),
            static=True,
        )


def log_plan(
    rec: rr.RecordingStream,
    plan: Mapping,
    *,
    robots: Sequence[str],
    cells: Sequence[Mapping[str, Box]],
    reference: Mapping[str, np.ndarray],
) -> None:
    """The plan: cells per step and the certificate on the ``step`` timeline; reference paths."""
    for i, r in enumerate(robots):
        if r in reference and len(reference[r]):
            rec.log(
                f"world/plan/path/{_esc(r)}",
                rr.LineStrips3D([_lift(reference[r])], colors=[_robot_rgb(i)], radii=0.03),
                static=True,
            )
    for k, step in enumerate(cells):
        rec.set_time("step", sequence=k)
        boxes = [step[r].lifted() for r in robots]
        rec.log(
            "world/plan/cells",
            rr.Boxes3D(
                mins=[b.lo for b in boxes],
                sizes=[b.size for b in boxes],
                colors=[_robot_rgb(i) for i in range(len(robots))],
                labels=[f"{r}@{k}" for r in robots],
                fill_mode=rr.components.FillMode.MajorWireframe,
            ),
        )
    for entry in plan.get("certificate", []) or []:
        rec.set_time("step", sequence=int(entry.get("step", 0)))
        c = entry.get("cell", {})
        rec.log(
            "log/certificate",
            rr.TextLog(
                f"step {entry.get('step')}: {entry.get('robot')} in {c.get('min')}..{c.get('max')} "
                f"-> {entry.get('target')}: {entry.get('status')} ({entry.get('proof')})",
                level="INFO",
            ),
        )
    rec.reset_time()


def log_drones(
    rec: rr.RecordingStream,
    report: Mapping,
    *,
    robots: Sequence[str],
    attitudes: Mapping[str, np.ndarray],
    trail_every: int = 6,
) -> None:
    """Drone poses per tick (columns) and decimated trails on the ``sim_time`` timeline."""
    ticks = np.asarray(report["ticks"], dtype=np.float64)
    times = rr.TimeColumn("sim_time", duration=ticks)
    for i, r in enumerate(robots):
        pos = _lift(report["trajectory"][r])
        q = attitudes.get(r)
        quat = np.asarray(q, dtype=np.float64) if q is not None and len(q) == len(pos) else None
        rec.send_columns(
            f"world/drones/{_esc(r)}",
            indexes=[times],
            columns=rr.Transform3D.columns(translation=pos, quaternion=quat),
        )
        rec.log(
            f"world/drones/{_esc(r)}/body",
            rr.Points3D([[0, 0, 0]], radii=0.15, colors=[_robot_rgb(i)], labels=[r]),
            static=True,
        )
        for j in range(0, len(pos), trail_every):
            rec.set_time("sim_time", duration=float(ticks[j]))
            rec.log(
                f"world/trails/{_esc(r)}",
                rr.LineStrips3D(
                    [pos[: j + 1 : 2] if j > 2 else pos[: j + 1]],
                    colors=[_robot_rgb(i)],
                    radii=0.04,
                ),
            )
    rec.reset_time()


def log_atoms(rec: rr.RecordingStream, report: Mapping) -> None:
    """Per-atom truth (1 / 0 / 0.5) and the plan step and excursion as time series."""
    times = rr.TimeColumn("sim_time", duration=np.asarray(report["ticks"], dtype=np.float64))
    for atom, vals in report["atoms"].items():
        y = np.array([0.5 if v is None else float(bool(v)) for v in vals], dtype=np.float64)
        path = f"atoms/{_esc(atom)}"
        rec.log(path, rr.SeriesLines(names=[atom], widths=[2.0]), static=True)
        rec.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=y))
    rec.log("status/plan_step", rr.SeriesLines(names=["plan step"]), static=True)
    rec.send_columns(
        "status/plan_step",
        indexes=[times],
        columns=rr.Scalars.columns(scalars=np.asarray(report["plan_step"], float)),
    )
    exc = report.get("excursion_m")
    if exc is not None:
        rec.log("status/excursion_m", rr.SeriesLines(names=["excursion (m)"]), static=True)
        rec.send_columns(
            "status/excursion_m",
            indexes=[times],
            columns=rr.Scalars.columns(scalars=np.asarray(exc, float)),
        )


def _sight_targets(scene: Scene, name: str, *, corners: bool = True) -> np.ndarray | None:
    """The region's centre, and its (slightly inset) corners when ``corners``."""
    try:
        box = scene.region(name).box
    except StopIteration:
        return None
    if not corners:
        return box.center[None, :]
    inset = (box.hi_arr - box.lo_arr) * 1e-3
    pts = Box.of(box.lo_arr + inset, box.hi_arr - inset).corners()
    return np.concatenate([pts, box.center[None, :]], axis=0)


def log_sight(
    rec: rr.RecordingStream,
    scene: Scene,
    report: Mapping,
    *,
    world,
    robots: Sequence[str],
    every: int = 12,
) -> None:
    """Decimated lines of sight from each drone to the targets of its visible atoms.

    Every ``every`` ticks, one ``LineStrips3D`` per robot (``world/sight/<robot>``): lines to each
    target region's corners and centre (only the centres when the formula has more than 8
    robot-target pairs) or to the target drone, green when free, red when blocked.
    """
    if world is None:
        return
    ticks = report["ticks"]
    pairs: dict[str, list[str]] = {}
    for atom in report["atoms"]:
        if atom.startswith("visible(") and atom.endswith(")"):
            a, b = atom[len("visible(") : -1].split(",", 1)
            if a in robots:
                pairs.setdefault(a, []).append(b)
    corners = sum(len(v) for v in pairs.values()) <= 8  # fewer lines when crowded
    regions = {}
    for targets in pairs.values():
        for b in targets:
            if b not in report["trajectory"] and b not in regions:
                q = _sight_targets(scene, b, corners=corners)
                if q is not None:
                    regions[b] = q
    for j in range(0, len(ticks), every):
        rec.set_time("sim_time", duration=float(ticks[j]))
        for a, targets in pairs.items():
            ends = [
                np.asarray([report["trajectory"][b][j]], dtype=np.float64)
                if b in report["trajectory"]
                else regions[b]
                for b in targets
                if b in report["trajectory"] or b in regions
            ]
            if not ends:
                continue
            q = np.concatenate(ends, axis=0)
            p = np.repeat(
                np.asarray(report["trajectory"][a][j], dtype=np.float64)[None, :], len(q), 0
            )
            blocked = np.asarray(world.segments_blocked(p, q), dtype=bool)
            strips = np.stack([_lift(p), _lift(q)], axis=1)
            colours = np.where(blocked[:, None], BLOCKED_RGB, FREE_RGB).astype(np.uint8)
            rec.log(f"world/sight/{_esc(a)}", rr.LineStrips3D(strips, radii=0.02, colors=colours))
    rec.reset_time()


def log_events(rec: rr.RecordingStream, report: Mapping) -> None:
    """Steps reached, pushes, collisions and the verdict as text on ``sim_time``."""
    ticks = report["ticks"]
    steps = report["plan_step"]
    for j in range(1, len(steps)):
        if steps[j] != steps[j - 1]:
            rec.set_time("sim_time", duration=float(ticks[j]))
            rec.log("log/events", rr.TextLog(f"plan step {steps[j]} reached", level="DEBUG"))
    for push in report.get("faults", {}).get("push", []):
        if push["tick"] < len(ticks):
            rec.set_time("sim_time", duration=float(ticks[push["tick"]]))
            who = ",".join(push["robots"]) or "all drones"
            rec.log("log/events", rr.TextLog(f"push {push['delta']} m on {who}", level="WARN"))
    for c in report.get("collisions", []):
        rec.set_time("sim_time", duration=float(ticks[c["tick"]]))
        rec.log(
            "log/events", rr.TextLog(f"collision: {c['robot']} with {c['with']}", level="ERROR")
        )
    log_verdict(rec, report)
    rec.reset_time()


def log_verdict(rec: rr.RecordingStream, report: Mapping) -> None:
    """The verdict, at the violation tick (or the last tick), as a ``TextLog``."""
    ticks = report["ticks"]
    vt = report.get("violation_tick")
    j = vt if vt is not None else len(ticks) - 1
    rec.set_time("sim_time", duration=float(ticks[j]))
    text = f"verdict: {report['verdict']}"
    if vt is not None:
        text += f" at tick {vt} (t = {ticks[vt]:.3f} s): " + ", ".join(
            report.get("violation_atoms") or ["?"]
        )
    level = {"SATISFIED": "INFO", "VIOLATED": "ERROR"}.get(report["verdict"], "WARN")
    rec.log("log/verdict", rr.TextLog(text, level=level))


def recording_enabled() -> bool:
    """False when the user disabled rerun with ``RERUN=off`` (or 0 / false / no)."""
    return os.environ.get("RERUN", "").strip().lower() not in ("off", "0", "false", "no")


def record_run(
    path: str | Path,
    scene: Scene,
    plan: Mapping,
    *,
    report: Mapping,
    cells: Sequence[Mapping[str, Box]],
    reference: Mapping[str, np.ndarray],
    attitudes: Mapping[str, np.ndarray],
    world=None,
    solids=None,
    roles: Mapping[str, str] | None = None,
    versions: Sequence[tuple[int, Mapping]] = (),
) -> bool:
    """Write the recording of one run to ``path`` atomically (temporary file, then rename);
    ``versions``: (tick, plan) of each replanned plan (:mod:`execution.recording_replans`).

    Returns:
        True when written; False when ``RERUN=off`` disabled recording (nothing written).
    """
    if not recording_enabled():
        return False
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if solids is None:
        solids = build_solids(scene)
    robots = [r.name for r in scene.robots]
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".rrd", dir=path.parent)
    os.close(fd)
    try:
        rec = rr.RecordingStream("parkrangers", recording_id=f"{scene.name}-{report.get('seed', 0)}")
        rec.set_log_time_enabled(False)  # same run, same file contents (but for the ids)
        rec.save(tmp, default_blueprint=blueprint())
        rec.send_recording_name(f"{scene.name}: {report['verdict']}")
        log_scene(rec, scene, solids=solids, roles=roles or {})
        log_plan(rec, plan, robots=robots, cells=cells, reference=reference)
        log_drones(rec, report, robots=robots, attitudes=attitudes)
        log_atoms(rec, report)
        log_sight(rec, scene, report, world=world, robots=robots)
        log_events(rec, report)
        log_replans(rec, report, versions=versions, robots=robots, dims=scene.dimensions)
        rec.flush()
        rec.disconnect()
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return True
