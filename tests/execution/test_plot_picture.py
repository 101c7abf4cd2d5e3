"""The run picture: where each target was first seen, and a side view that hides no region."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

from matplotlib.patches import Rectangle  # noqa: E402

from execution.analysis import region_roles  # noqa: E402
from execution.plot import FIRST_SEEN, first_seen, plot_run  # noqa: E402
from planner.ltl import parse  # noqa: E402
from planner.scene import load_scene  # noqa: E402
from tests.paths import EXECUTION_DATA as DATA  # noqa: E402

TRAJ = [[2.0, 2.0, 3.0], [3.0, 2.5, 3.5], [4.0, 3.0, 4.0], [5.0, 3.0, 4.0]]


def _report(scene):
    return {
        "verdict": "SATISFIED",
        "trajectory": {"x": TRAJ},
        "ticks": [0.0, 0.02, 0.04, 0.06],
        "atoms": {"visible(x,R)": [False] * 4, "visible(x,G)": [False, None, True, True]},
    }


def test_first_seen_is_the_first_true_tick_only():
    rep = _report(None)
    assert first_seen(rep) == [("x", "G", 2)]  # None (partial) is not "seen"; R never is
    rep["atoms"]["visible(x,G)"] = [None] * 4
    assert first_seen(rep) == []


def test_picture_marks_the_first_sighting_and_keeps_regions_on_top():
    scene = load_scene(DATA / "wall_one.toml")
    roles = region_roles(parse(scene.spec.formula), [r.name for r in scene.regions])
    fig = plot_run(scene, None, _report(scene), roles=roles)
    top, side = fig.axes[:2]
    for ax, (i, j) in ((top, (0, 1)), (side, (0, 2))):
        stars = [ln for ln in ax.get_lines() if ln.get_marker() == "*"]
        assert len(stars) == 1 and (stars[0].get_xdata()[0], stars[0].get_ydata()[0]) == (
            TRAJ[2][i],
            TRAJ[2][j],
        )
        sight = [
            ln for ln in ax.get_lines() if ln.get_linestyle() == ":" and len(ln.get_xdata()) == 2
        ]
        g = next(r.box for r in scene.regions if r.name == "G")
        assert any(
            ln.get_xdata()[1] == (g.lo[i] + g.hi[i]) / 2
            and ln.get_ydata()[1] == (g.lo[j] + g.hi[j]) / 2
            for ln in sight
        )
    assert any(t.get_text() == FIRST_SEEN for t in fig.legends[0].get_texts())
    # side view: every region outline is drawn above every obstacle; obstacles are faded there
    rects = [p for p in side.patches if isinstance(p, Rectangle)]
    edges = [p for p in rects if not p.get_fill()]
    obstacles = [p for p in rects if p.get_fill() and p.get_zorder() == 2]
    assert len(edges) == len(scene.regions) and obstacles
    others = [p.get_zorder() for p in rects if p.get_fill()] + [
        c.get_zorder() for c in side.collections
    ]
    assert min(p.get_zorder() for p in edges) > max(others)
    assert all(p.get_alpha() < 0.5 for p in obstacles)
