"""``parkrangers bench --scale`` bookkeeping: rows, caps, growth fits, memory stages, plot."""

from __future__ import annotations

import argparse
import multiprocessing as mp
import resource

import pytest

from execution.bench import render_table
from execution.bench_scale import (
    SCALE_FAMILY,
    check_scale_args,
    fit_exponent,
    growth,
    plot_scale,
    select_rows,
    stage_memory,
)
from planner.core.errors import InputError


def test_family_covers_the_issue_rows():
    assert {t for t, d, team in SCALE_FAMILY if d == 2 and not team} == {16, 32, 64, 128, 256}
    assert {(d, team) for t, d, team in SCALE_FAMILY if t == 64 and d > 2} == {
        (8, False),
        (8, True),
        (16, False),
        (16, True),
    }
    assert select_rows(["farm-64t-16d-team"]) == [(64, 16, True)]
    assert select_rows(None) == list(SCALE_FAMILY)


def test_exponent_of_exact_power_laws():
    xs = [16, 32, 64, 128]
    assert fit_exponent(xs, [3.0 * x**2 for x in xs]) == pytest.approx(2.0)
    assert fit_exponent(xs, [0.5 * x**1.5 for x in xs]) == pytest.approx(1.5)
    assert fit_exponent([16], [1.0]) is None


def _row(t, status, total, d=2, team=False):
    return {
        "scene": f"farm-{t}t-{d}d",
        "pipeline": "fast",
        "status": status,
        "turbines": t,
        "drones": d,
        "team": team,
        "stats": {"total_s": total},
        "peak_rss_mb": 10.0 * t,
        "time_limit_s": 100.0,
        "check_s": 0.5 if status == "found" else None,
        "validated": True if status == "found" else None,
    }


def test_growth_uses_found_two_drone_rows_only():
    rows = [
        _row(16, "found", 2.0),
        _row(32, "found", 8.0),
        _row(64, "budget_exhausted", 100.0),
        _row(64, "found", 1.0, d=8),
    ]
    fits = growth(rows)
    assert fits["time_exponent"] == pytest.approx(2.0)
    assert fits["memory_exponent"] == pytest.approx(1.0)


def test_capped_rows_show_the_cap_not_a_time_and_ratio_is_plan_over_check():
    lines = render_table([_row(16, "found", 2.0), _row(64, "budget_exhausted", 100.0)]).splitlines()
    assert "plan/check" in lines[0]
    assert lines[2].split()[-1] == "4.0"  # 2.0 s planning over 0.5 s checking
    assert "cap 100" in lines[3] and "100.00" not in lines[3]


def test_bad_arguments_fail_before_any_work(tmp_path):
    def ns(**kw):
        return argparse.Namespace(
            **{"scale_rows": None, "row_time_limit": None, "plot": None, **kw}
        )

    with pytest.raises(InputError, match="--scale-rows: unknown row 'farm-1t-2d'"):
        check_scale_args(ns(scale_rows=["farm-1t-2d"]))
    for bad in (0.0, -5.0, float("nan")):
        with pytest.raises(InputError, match="--row-time-limit"):
            check_scale_args(ns(row_time_limit=bad))
    with pytest.raises(InputError, match="--plot"):
        check_scale_args(ns(plot=str(tmp_path / "missing" / "x.png")))
    check_scale_args(
        ns(scale_rows=["farm-16t-2d"], row_time_limit=5.0, plot=str(tmp_path / "a.png"))
    )


class _Fake:
    def __init__(self):
        self.n = 0

    def label(self, mb):
        block = bytearray(int(mb * 2**20))
        block[::4096] = b"x" * len(block[::4096])  # touch every page
        return len(block)

    def smt(self):
        return 0


def _measure(conn):
    saved = (_Fake.__init__, _Fake.label, _Fake.smt)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    with stage_memory(_Fake) as grown:
        fake = _Fake()
        fake.label(peak + 32)  # above the process's old peak: the peak must grow
        fake.smt()
    conn.send((grown, (_Fake.__init__, _Fake.label, _Fake.smt) == saved))


def test_stage_memory_attributes_growth_and_restores_the_class():
    ctx = mp.get_context("spawn")  # a fresh process: a small peak to grow past
    parent, child = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_measure, args=(child,))
    proc.start()
    grown, restored = parent.recv()
    proc.join()
    assert restored
    assert grown["labels"] >= 32 and grown["smt"] < 1 and grown["lattice"] < 1


def test_plot_writes_a_png(tmp_path):
    out = tmp_path / "scale.png"
    plot_scale(
        [_row(16, "found", 2.0), _row(32, "found", 8.0), _row(64, "budget_exhausted", 100.0)],
        str(out),
    )
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
