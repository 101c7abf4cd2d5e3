"""The closed loop's part of the rerun recording (:mod:`execution.recording` calls it).

| entity | what | timeline |
|---|---|---|
| ``world/plan/v<n>/cells`` | ``Boxes3D``: plan version n's planned cells at its step k (version 0 is ``world/plan/cells``) | ``step`` (counted on over versions) |
| ``world/added/<i>`` | ``Boxes3D`` of a box added at run time, from the tick it appears | ``sim_time`` |
| ``status/replans`` | ``Scalars``: the number of replannings so far | ``sim_time`` |
| ``log/events`` | ``TextLog``: each trigger (excursion, atom, obstacle) and each replan's outcome | ``sim_time`` |
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import rerun as rr

from execution.report import replan_line
from execution.trajectory import parse_cells
from planner.core.geometry import Box

ADDED_RGB = (120, 60, 20)
VERSION_RGB = ((255, 127, 14), (188, 189, 34), (23, 190, 207), (227, 119, 194))


def log_replans(
    rec: rr.RecordingStream,
    report: Mapping,
    *,
    versions: Sequence[tuple[int, Mapping]],
    robots: Sequence[str],
    dims: int,
) -> None:
    """Plan versions on ``step``; added boxes, triggers and replans on ``sim_time``."""
    ticks = report["ticks"]
    steps = report["plan_step"]
    for n, (tick, plan) in enumerate(versions, start=1):
        cells = parse_cells(plan, dims)[1]
        first = steps[min(tick, len(steps) - 1)]
        colour = VERSION_RGB[(n - 1) % len(VERSION_RGB)]
        for k, step in enumerate(cells):
            rec.set_time("step", sequence=first + k)
            boxes = [step[r].lifted() for r in robots]
            rec.log(
                f"world/plan/v{n}/cells",
                rr.Boxes3D(
                    mins=[b.lo for b in boxes],
                    sizes=[b.size for b in boxes],
                    colors=[colour] * len(boxes),
                    labels=[f"{r}@{k} (plan {n})" for r in robots],
                    fill_mode=rr.components.FillMode.MajorWireframe,
                ),
            )
    rec.reset_time()
    for i, ob in enumerate(report.get("faults", {}).get("add_obstacle", [])):
        if ob["tick"] < len(ticks):
            rec.set_time("sim_time", duration=float(ticks[ob["tick"]]))
            b = Box.of(ob["min"], ob["max"]).lifted(obstacle=True)
            rec.log(
                f"world/added/{i}",
                rr.Boxes3D(
                    mins=[b.lo],
                    sizes=[b.size],
                    colors=[ADDED_RGB],
                    labels=[f"added at tick {ob['tick']}"],
                    fill_mode=rr.components.FillMode.Solid,
                ),
            )
    rec.log("status/replans", rr.SeriesLines(names=["replans"]), static=True)
    rec.set_time("sim_time", duration=0.0)
    rec.log("status/replans", rr.Scalars(0.0))
    for n, entry in enumerate(report.get("replans", []), start=1):
        rec.set_time("sim_time", duration=float(ticks[min(entry["trigger_tick"], len(ticks) - 1)]))
        rec.log("log/events", rr.TextLog(f"trigger: {entry['trigger']}: {entry.get('detail', '')}", level="WARN"))
        rec.set_time("sim_time", duration=float(ticks[min(entry["tick"], len(ticks) - 1)]))
        ok = entry.get("status") in ("found", "satisfied")
        rec.log("log/events", rr.TextLog(replan_line(entry), level="INFO" if ok else "ERROR"))
        rec.log("status/replans", rr.Scalars(float(n)))
    rec.reset_time()
