"""``parkrangers bench`` bookkeeping: team formulas, speed-ups, the table (no planning here)."""

from __future__ import annotations

from execution.bench import PAPER_TABLE_1, _speedup, render_table
from execution.bench_scale import with_team
from planner.ltl import parse


def test_with_team_pairs_consecutive_drones_and_parses():
    f = with_team("F visible(x, R)", ["x", "y", "z", "w", "v"])
    assert f == "(F visible(x, R)) & G (visible(x, y) & visible(z, w))"
    parse(f)
    assert with_team("F visible(x, R)", ["x"]) == "F visible(x, R)"


def _row(pipeline, status, total, scene="wildlife-count"):
    return {"scene": scene, "pipeline": pipeline, "status": status, "plan_steps": 5,
            "stats": {"total_s": total, "planning_s": total / 2, "nodes_processed": 10},
            "validated": status == "found"}


def test_speedup_is_a_lower_bound_when_the_paper_run_was_capped():
    assert _speedup(_row("fast", "found", 2.0), _row("paper", "found", 200.0)) == (100.0, False)
    assert _speedup(_row("fast", "found", 2.0), _row("paper", "budget_exhausted", 600.0)) == (
        300.0, True)
    assert _speedup(_row("fast", "infeasible", 2.0), _row("paper", "found", 9.0)) == (None, False)


def test_table_has_one_row_per_run_plus_the_published_figures():
    rows = [_row("fast", "found", 2.0), _row("paper", "budget_exhausted", 600.0)]
    lines = render_table(rows).splitlines()
    assert lines[0].split()[:3] == ["scene", "pipeline", "status"]
    assert len(lines) == 2 + len(rows) + 1  # header, rule, runs, the paper's own row
    assert ">=300x" in lines[2] and "yes" in lines[2]
    published = PAPER_TABLE_1["wildlife-count"]
    assert f"{published['total_s']:.2f}" in lines[-1]


def test_each_ablation_row_switches_exactly_one_ingredient():
    import dataclasses

    from execution.bench import ABLATION, PIPELINES

    def flat(p):
        d = dataclasses.asdict(p)
        return {**{k: v for k, v in d.items() if k != "ingredients"}, **d["ingredients"]}

    fast = flat(PIPELINES["fast"])
    for name, pipe in ABLATION.items():
        diff = {k for k, v in flat(pipe).items() if fast[k] != v}
        assert len(diff) == 1, (name, diff)
    assert PIPELINES["paper"].fixed_n == 10 and PIPELINES["fast"].fixed_n is None
