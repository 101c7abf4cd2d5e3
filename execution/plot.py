"""Top-down (x-y) and side (x-z) picture of a run: obstacles, regions, planned cells, flown path.

For people without the rerun viewer. Matplotlib with the Agg backend (no display needed);
2D scenes get the top-down view only. Colours: regions red when the formula only avoids
them, green when it only targets them, orange when both, blue otherwise; one colour per robot
for its planned cells (dashed outlines, numbered by plan step) and its flown path. Where a
robot first saw each target (the first tick its ``visible`` atom was true) a star marks its
position, with a dotted line of sight to the target. The side view projects every obstacle
along y, so it draws them faded and behind the regions: a target behind a building (in y)
stays visible rather than looking buried in it. Boxes added at run time are hatched brown;
each replan is a numbered diamond at the drones' positions (closed loop, ``replans``).
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from execution.cliutil import write_atomic  # noqa: E402
from execution.trajectory import parse_cells  # noqa: E402
from planner.core.geometry import Box  # noqa: E402
from planner.scene import BoxObstacle, HeightmapObstacle, Scene  # noqa: E402

ROLE_COLOURS = {"avoid": "#d62728", "target": "#2ca02c", "mixed": "#ff7f0e", "other": "#1f77b4"}
ROBOT_COLOURS = ("#1f77b4", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#7f7f7f")
OBSTACLE_COLOUR = "#6b6b6b"
REGION_EDGE_Z = 6  # region outlines above every obstacle, cell and terrain artist
FIRST_SEEN = "first seen"


def first_seen(report: Mapping) -> list[tuple[str, str, int]]:
    """(robot, target, tick) of the first tick each ``visible(robot,target)`` atom was true."""
    out = []
    for atom, values in report.get("atoms", {}).items():
        if not (atom.startswith("visible(") and atom.endswith(")")):
            continue
        a, b = atom[len("visible(") : -1].split(",", 1)
        tick = next((i for i, v in enumerate(values) if v is True), None)
        if tick is not None and tick < len(report["trajectory"].get(a, [])):
            out.append((a, b, tick))
    return out


def _lift(p) -> list[float]:
    return [*map(float, p), 0.5][:3] if len(p) == 2 else [float(v) for v in p]


def _draw_first_seen(ax, scene: Scene, report: Mapping, *, axes: tuple[int, int]) -> None:
    """A star where each target was first seen, and a dotted line of sight to it."""
    boxes = {g.name: g.box.lifted() for g in scene.regions}
    i, j = axes
    for n, (a, b, tick) in enumerate(first_seen(report)):
        p = _lift(report["trajectory"][a][tick])
        if b in boxes:
            q = [(lo + hi) / 2 for lo, hi in zip(boxes[b].lo, boxes[b].hi)]
        else:
            q = _lift(report["trajectory"][b][tick])
        ax.plot([p[i], q[i]], [p[j], q[j]], ":", color="#2ca02c", lw=1.2, zorder=8)
        ax.plot(
            p[i],
            p[j],
            "*",
            color="#2ca02c",
            mec="black",
            ms=11,
            zorder=9,
            label=FIRST_SEEN if n == 0 else None,
        )


def robot_colour(i: int) -> str:
    """The matplotlib colour of robot ``i`` (scene order)."""
    return ROBOT_COLOURS[i % len(ROBOT_COLOURS)]


def _rect(ax, box: Box, axes: tuple[int, int], **kw) -> None:
    lo, hi = box.lifted().lo, box.lifted().hi
    i, j = axes
    ax.add_patch(Rectangle((lo[i], lo[j]), hi[i] - lo[i], hi[j] - lo[j], **kw))


def _draw_obstacles(ax, scene: Scene, solids, *, axes: tuple[int, int]) -> None:
    side = axes[1] == 2
    for k, obs in enumerate(scene.obstacles):
        if isinstance(obs, BoxObstacle):
            _rect(
                ax,
                obs.box,
                axes,
                facecolor=OBSTACLE_COLOUR,
                edgecolor="black",
                lw=0.6,
                alpha=0.3 if side else 0.75,  # projected along y: may lie in front of a region
                zorder=2,
            )
        elif isinstance(obs, HeightmapObstacle):
            _draw_terrain(ax, scene, obs, side=side)
        elif solids is not None:  # meshes, turbines: projected triangles
            s = solids[k]
            tri = s.vertices[s.faces][:, :, list(axes)]
            ax.add_collection(
                PolyCollection(
                    tri, facecolors=OBSTACLE_COLOUR, edgecolors="none", alpha=0.35, zorder=2
                )
            )


def _draw_terrain(ax, scene: Scene, obs: HeightmapObstacle, *, side: bool) -> None:
    h = np.asarray(obs.heights, dtype=np.float64)
    ny, nx = h.shape
    xs = np.linspace(obs.footprint.lo[0], obs.footprint.hi[0], nx)
    ys = np.linspace(obs.footprint.lo[1], obs.footprint.hi[1], ny)
    if side:  # silhouette: highest terrain along y at each x, filled down to the floor
        zmin = scene.bounds.lo[2]
        ax.fill_between(xs, zmin, h.max(axis=0), color="#a0855b", alpha=0.35, lw=0, zorder=1)
        ax.plot(xs, h.max(axis=0), color="#6b5534", lw=0.8, zorder=1)
        return
    if nx >= 2 and ny >= 2 and np.ptp(h) > 0:
        cs = ax.contourf(xs, ys, h, levels=10, cmap="Greys", alpha=0.3, zorder=0)
        ax.contour(
            xs, ys, h, levels=cs.levels, colors="#6b5534", linewidths=0.3, alpha=0.6, zorder=0
        )


def _draw_regions(ax, scene: Scene, roles: Mapping[str, str], *, axes: tuple[int, int]) -> None:
    crowded = len(scene.regions) > 8  # many regions: small labels, top view only
    for reg in scene.regions:
        c = ROLE_COLOURS[roles.get(reg.name, "other")]
        _rect(ax, reg.box, axes, facecolor=c, edgecolor=c, alpha=0.25, lw=1.5, zorder=3)
        _rect(ax, reg.box, axes, fill=False, edgecolor=c, lw=1.5, zorder=REGION_EDGE_Z)
        b = reg.box.lifted()
        i, j = axes
        if crowded and j == 2:
            continue
        ax.text(
            b.hi[i],
            b.hi[j],
            f"{reg.name} ",
            color=c,
            fontsize=5.5 if crowded else 9,
            fontweight="normal" if crowded else "bold",
            va="top",
            ha="right",
            zorder=6,
            clip_on=True,
        )


def _draw_cells(ax, robots, cells, *, axes: tuple[int, int]) -> None:
    """Dashed outline of every planned cell (projected), labelled with its plan steps."""
    i, j = axes
    for ri, r in enumerate(robots):
        seen: dict[tuple, list[int]] = {}
        for k, step in enumerate(cells):
            b = step[r].lifted()
            seen.setdefault((b.lo[i], b.lo[j], b.hi[i], b.hi[j]), []).append(k)
        for (x0, y0, x1, y1), ks in seen.items():
            col = robot_colour(ri)
            ax.add_patch(
                Rectangle(
                    (x0, y0),
                    x1 - x0,
                    y1 - y0,
                    fill=False,
                    edgecolor=col,
                    lw=0.9,
                    ls="--",
                    alpha=0.8,
                    zorder=4,
                )
            )
            label = ",".join(map(str, ks)) if len(ks) <= 4 else f"{ks[0]}-{ks[-1]}"
            ax.text(
                x0 + 0.02 * (x1 - x0) + ri * 0.0,
                y1 - 0.02 * (y1 - y0),
                label,
                color=col,
                fontsize=6,
                ha="left",
                va="top",
                alpha=0.9,
                zorder=5,
                clip_on=True,
            )


def _draw_paths(ax, report: Mapping, robots, *, axes: tuple[int, int]) -> None:
    vt = report.get("violation_tick")
    for ri, r in enumerate(robots):
        pts = np.asarray(report["trajectory"].get(r, []), dtype=np.float64)
        if pts.size == 0:
            continue
        if pts.shape[1] == 2:
            pts = np.column_stack([pts, np.full(len(pts), 0.5)])
        i, j = axes
        col = robot_colour(ri)
        # a push teleports the drone: draw the jump dotted, the flight solid
        cuts = sorted(
            p["tick"]
            for p in report.get("faults", {}).get("push", [])
            if 0 < p["tick"] < len(pts) and (not p.get("robots") or r in p["robots"])
        )
        bounds = [0, *cuts, len(pts)]
        for n, (a, b) in enumerate(zip(bounds, bounds[1:])):
            ax.plot(
                pts[a:b, i],
                pts[a:b, j],
                color=col,
                lw=1.6,
                zorder=7,
                label=f"{r} flown" if n == 0 else None,
            )
            if a > 0:
                ax.plot(
                    pts[a - 1 : a + 1, i],
                    pts[a - 1 : a + 1, j],
                    color=col,
                    lw=1.0,
                    ls=":",
                    zorder=7,
                )
        ax.plot(pts[0, i], pts[0, j], "o", color=col, ms=5, zorder=8)
        ax.plot(pts[-1, i], pts[-1, j], "s", color=col, ms=5, zorder=8)
        if vt is not None and vt < len(pts):
            ax.plot(pts[vt, i], pts[vt, j], "X", color="#d62728", ms=10, mec="black", zorder=9)
    for c in report.get("collisions", []):
        pts = report["trajectory"].get(c["robot"])
        if pts and c["tick"] < len(pts):
            p = list(pts[c["tick"]]) + [0.5]
            ax.plot(p[axes[0]], p[axes[1]], "*", color="black", ms=12, zorder=9)


def _draw_replans(ax, report: Mapping, robots, *, axes: tuple[int, int]) -> None:
    """Boxes added at run time (hatched) and, at each replan, every drone's position (a black
    diamond numbered by the replan).
    """
    i, j = axes
    for ob in report.get("faults", {}).get("add_obstacle", []):
        box = Box.of(ob["min"], ob["max"]).lifted(obstacle=True)
        _rect(ax, box, axes, fc="#7a3c14", ec="black", alpha=0.45, hatch="//", zorder=4)
    for n, entry in enumerate(report.get("replans", []), start=1):
        for r in robots:
            pts = report["trajectory"].get(r, [])
            if entry["tick"] < len(pts):
                p = [*pts[entry["tick"]], 0.5][:3]
                ax.plot(p[i], p[j], "D", color="white", mec="black", ms=7, zorder=10)
                ax.annotate(str(n), (p[i], p[j]), xytext=(4, 4), textcoords="offset points", fontsize=7, zorder=10)


def plot_run(
    scene: Scene,
    plan: Mapping | None,
    report: Mapping,
    *,
    roles: Mapping[str, str] | None = None,
    solids=None,
    dpi: int = 130,
    title: str | None = None,
):
    """The figure (matplotlib ``Figure``) of one run; see the module docstring.

    Args:
        scene: the scene flown.
        plan: the plan dict (``None``: no cells drawn).
        report: the run report (trajectory, verdict, violation tick, collisions).
        roles: region name -> avoid / target / mixed / other.
        solids: ``planner.world.shapes.build_solids(scene)`` for mesh and turbine outlines.
        title: replaces the verdict line (scene previews, which have no flight).
    """
    roles = roles or {}
    robots = [r.name for r in scene.robots]
    cells = parse_cells(plan, scene.dimensions)[1] if plan else ()
    views = [("top-down (x, y)", (0, 1))]
    if scene.dimensions == 3:
        views.append(("side (x, z)", (0, 2)))
    b = scene.bounds.lifted()
    panel_w = 5.4
    ratio = max(b.size[j] / b.size[i] for _, (i, j) in views)
    fig, axs = plt.subplots(
        1,
        len(views),
        figsize=(panel_w * len(views) + 0.6, 1.3 + (panel_w - 0.6) * min(ratio, 1.4)),
        dpi=dpi,
        squeeze=False,
    )
    for ax, (view, axes) in zip(axs[0], views):
        _draw_obstacles(ax, scene, solids, axes=axes)
        _draw_regions(ax, scene, roles, axes=axes)
        if cells:
            _draw_cells(ax, robots, cells, axes=axes)
        _draw_paths(ax, report, robots, axes=axes)
        _draw_replans(ax, report, robots, axes=axes)
        _draw_first_seen(ax, scene, report, axes=axes)
        _frame(ax, b, axes=axes, title=view)
    _legend(fig, axs[0][0], scene, report=report, roles=roles, ncol=8 if len(views) > 1 else 4)
    _title(fig, scene, report, override=title)
    fig.tight_layout(rect=(0, 0.07 if len(views) > 1 else 0.11, 1, 0.95))
    return fig


def _frame(ax, b, *, axes: tuple[int, int], title: str) -> None:
    """Limits (the scene bounds), equal aspect, axis labels, title and grid of one panel."""
    i, j = axes
    ax.set_xlim(b.lo[i], b.hi[i])
    ax.set_ylim(b.lo[j], b.hi[j])
    ax.set_aspect("equal")
    ax.set_xlabel("xyz"[i] + " (m)")
    ax.set_ylabel("xyz"[j] + " (m)")
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.3, alpha=0.4)


_ROLE_TEXT = {
    "avoid": "avoid (never be seen)",
    "target": "target (to see / reach)",
    "mixed": "avoid and target",
    "other": "other region",
}


def _legend(fig, ax, scene: Scene, *, report: Mapping, roles: Mapping[str, str], ncol: int) -> None:
    """One legend for the figure: the first panel's entries, region roles, cells, start, end."""
    handles, labels = ax.get_legend_handles_labels()
    present = set(roles.get(r.name, "other") for r in scene.regions)
    for k, text in _ROLE_TEXT.items():
        if k in present:
            handles.append(Rectangle((0, 0), 1, 1, color=ROLE_COLOURS[k], alpha=0.5))
            labels.append(text)
    handles += [
        Line2D([], [], color="black", ls="--", lw=0.9),
        Line2D([], [], color="black", marker="o", ls=""),
        Line2D([], [], color="black", marker="s", ls=""),
    ]
    labels += ["planned cells (plan steps)", "start", "end"]
    if report.get("violation_tick") is not None:
        handles.append(Line2D([], [], color="#d62728", marker="X", ls="", mec="black", ms=9))
        labels.append("violation")
    fig.legend(
        handles, labels, loc="lower center", ncol=min(ncol, len(labels)), fontsize=8, frameon=False
    )


def _title(fig, scene: Scene, report: Mapping, *, override: str | None) -> None:
    """The verdict (and violation), sim time and the largest excursion (or ``override``)."""
    verdict = report.get("verdict", "?")
    extra = ""
    if report.get("violation_tick") is not None:
        extra = f" at tick {report['violation_tick']} ({', '.join(report.get('violation_atoms') or [])})"
    fig.suptitle(
        override
        or f"{scene.name}: {verdict}{extra}   sim {report.get('sim_time_s', 0):.1f} s, "
        f"excursion {report.get('max_cell_excursion_m', 0):.3f} m",
        fontsize=11,
    )


def save_plot(path: str | Path, fig) -> None:
    """Write the figure as PNG atomically (temporary file in the same folder, then rename)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    write_atomic(path, buf.getvalue())
