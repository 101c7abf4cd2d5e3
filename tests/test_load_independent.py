"""No test may fail because the machine is slow: planning deadlines are explicit, never asserted.

Every ``solve_scene`` call in the tests names its ``time_limit_s`` (``NO_DEADLINE_S`` when the
test needs the answer, so the work, not the clock, bounds it; a small limit only where the test
is about running out of time), and no assertion reads a clock.
"""

from __future__ import annotations

import ast

from tests.paths import REPO

CLOCKS = {"perf_counter", "time", "monotonic", "process_time", "perf_counter_ns", "time_ns"}


def _test_files():
    return sorted((REPO / "tests").rglob("*.py"))


def test_every_solve_in_the_tests_names_its_deadline() -> None:
    missing = []
    for path in _test_files():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (
                isinstance(node, ast.Call)
                and getattr(node.func, "id", getattr(node.func, "attr", None)) == "solve_scene"
                and not any(k.arg in ("time_limit_s", None) for k in node.keywords)
            ):
                missing.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert missing == []


def test_no_assertion_reads_a_clock() -> None:
    found = []
    for path in _test_files():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not isinstance(node, ast.Assert):
                continue
            for sub in ast.walk(node):
                if isinstance(sub, ast.Call) and getattr(sub.func, "attr", None) in CLOCKS:
                    found.append(f"{path.relative_to(REPO)}:{node.lineno}")
    assert found == []


def test_no_test_carries_a_wall_clock_timeout_marker() -> None:
    hits = [
        str(p.relative_to(REPO))
        for p in _test_files()
        if "mark." + "timeout" in p.read_text(encoding="utf-8")
    ]
    assert hits == []
