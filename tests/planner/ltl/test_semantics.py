"""Finite-trace semantics and NNF: hand cases, reference semantics, NNF properties."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given

from planner.ltl import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
    is_nnf,
    nnf,
    parse,
    semantics,
    subformulas,
)
from planner.ltl import evaluate as _evaluate
from planner.ltl import evaluate_all as _evaluate_all
from tests.planner.ltl.generators import KEYS, fit, formulas, random_trace, ref_holds, traces


def evaluate(f, trace):  # the traces below leave out atoms that are False
    return _evaluate(f, fit(f, trace))


def evaluate_all(f, trace):
    return _evaluate_all(f, fit(f, trace))


VR, VG = "visible(x,R)", "visible(x,G)"
p, q = Atom("visible", "x", "R"), Atom("visible", "x", "G")


def ev(text: str, trace) -> bool:
    return evaluate(parse(text), trace)


@pytest.mark.parametrize(
    ("text", "trace", "expected"),
    [
        # strong vs weak next at the end of the trace
        ("X visible(x,R)", [{VR: True}], False),
        ("WX visible(x,R)", [{VR: True}], True),
        ("WX visible(x,R)", [{VR: True}, {VR: False}], False),
        ("!X visible(x,R)", [{VR: True}], True),  # = WX !p
        ("!X visible(x,R)", [{VR: True}, {VR: True}], False),
        ("!X visible(x,R)", [{VR: True}, {VR: None}], False),  # WX !p needs p false
        ("!WX visible(x,R)", [{VR: False}], False),  # = X !p
        ("X true", [{}], False),
        ("WX false", [{}], True),
        ("X X true", [{}, {}, {}], True),
        # three-valued atoms
        ("G !visible(x,R)", [{VR: False}, {VR: None}, {VR: False}], False),
        ("G !visible(x,R)", [{VR: False}, {}, {VR: False}], True),  # missing = False
        ("F visible(x,G)", [{VG: None}, {VG: None}], False),
        ("F !visible(x,G)", [{VG: None}, {VG: None}], False),
        ("F visible(x,G)", [{VG: None}, {VG: True}], True),
        ("visible(x,R) | !visible(x,R)", [{VR: None}], False),
        ("!(visible(x,R) & !visible(x,R))", [{VR: None}], False),  # = !p | p
        ("visible(x,R) -> visible(x,G)", [{VR: None, VG: False}], False),
        ("visible(x,R) -> visible(x,G)", [{VR: False, VG: None}], True),
        ("visible(x,R) <-> visible(x,G)", [{VR: None, VG: None}], False),
        ("visible(x,R) <-> visible(x,G)", [{VR: False, VG: False}], True),
        # until: b must come, a until then
        ("visible(x,R) U visible(x,G)", [{VR: True}, {VR: True}], False),
        ("visible(x,R) U visible(x,G)", [{VR: True}, {VG: True}], True),
        ("visible(x,R) U visible(x,G)", [{VG: True}], True),
        ("visible(x,R) U visible(x,G)", [{VR: None}, {VG: True}], False),
        ("!(visible(x,R) U visible(x,G))", [{VR: None, VG: None}], False),
        # release: b up to and including the first a, or b to the end
        ("visible(x,R) R visible(x,G)", [{VG: True}, {VG: True}], True),
        ("visible(x,R) R visible(x,G)", [{VG: True}], True),
        ("visible(x,R) R visible(x,G)", [{VR: True}], False),
        ("visible(x,R) R visible(x,G)", [{VR: True, VG: True}, {}], True),
        ("visible(x,R) R visible(x,G)", [{VG: True}, {VR: True}], False),
        ("visible(x,R) R visible(x,G)", [{VG: True}, {VG: None}], False),
        # weak until: like U, but a to the end also counts
        ("visible(x,R) W visible(x,G)", [{VR: True}, {VR: True}], True),
        ("visible(x,R) W visible(x,G)", [{VR: True}, {}], False),
        ("visible(x,R) W visible(x,G)", [{VG: True}], True),
        ("visible(x,R) W visible(x,G)", [{VR: None}], False),
        ("!(visible(x,R) W visible(x,G))", [{VR: True}, {VR: False}], True),
        ("!(visible(x,R) W visible(x,G))", [{VR: True}, {VR: True}], False),
        # F/G over the finite trace
        ("G F visible(x,R)", [{VR: True}, {}], False),
        ("G F visible(x,R)", [{}, {VR: True}], True),
        ("F G visible(x,R)", [{}, {VR: True}], True),
        ("G !visible(x,R) & F visible(x,G)", [{VR: False}, {VR: False, VG: True}], True),
    ],
)
def test_hand_cases(text: str, trace, expected: bool) -> None:
    assert ev(text, trace) is expected
    assert ref_holds(parse(text), trace) is expected  # the reference agrees with the table


def test_trace_errors() -> None:
    f = parse("F visible(x,R)")
    with pytest.raises(ValueError, match="non-empty"):
        _evaluate(f, [])
    with pytest.raises(TypeError):
        _evaluate(f, {VR: True})
    with pytest.raises(TypeError):
        _evaluate(f, [[VR]])


def test_numpy_and_integer_values_read_like_bools() -> None:
    f = parse("G (visible(x,R) & !visible(x,G))")
    assert evaluate(f, [{VR: np.True_, VG: np.False_}, {VR: 1, VG: 0}])
    assert not evaluate(f, [{VR: np.True_, VG: None}])


@given(formulas(), traces())
def test_evaluate_matches_reference_semantics(f, trace) -> None:
    assert evaluate(f, trace) == ref_holds(f, trace)


@given(formulas(), traces(max_size=5))
def test_evaluate_all_gives_every_suffix(f, trace) -> None:
    got = evaluate_all(f, trace)
    assert got.dtype == bool and got.shape == (len(trace),)
    assert [bool(v) for v in got] == [ref_holds(f, trace, i) for i in range(len(trace))]


@given(formulas(max_leaves=16), traces())
def test_nnf_preserves_meaning_and_is_nnf(f, trace) -> None:
    g = nnf(f)
    assert is_nnf(g)
    assert ref_holds(g, trace) == ref_holds(f, trace)
    assert ref_holds(nnf(Not(f)), trace) == ref_holds(Not(f), trace)
    assert nnf(g) == g  # idempotent


@given(formulas(max_leaves=16), traces())
def test_negation_is_exclusive_and_exhaustive_on_two_valued_traces(f, trace) -> None:
    two = [{k: bool(obs.get(k)) for k in KEYS} for obs in trace]
    assert evaluate(f, two) != evaluate(Not(f), two)
    # with None both may fail, never both hold
    assert not (evaluate(f, trace) and evaluate(Not(f), trace))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("!X visible(x,R)", WeakNext(Not(p))),
        ("!WX visible(x,R)", Next(Not(p))),
        ("!(visible(x,R) U visible(x,G))", Release(Not(p), Not(q))),
        ("!(visible(x,R) R visible(x,G))", Until(Not(p), Not(q))),
        ("!F visible(x,R)", Always(Not(p))),
        ("!G visible(x,R)", Eventually(Not(p))),
        ("visible(x,R) W visible(x,G)", Release(q, Or(p, q))),
        ("!(visible(x,R) W visible(x,G))", Until(Not(q), And(Not(p), Not(q)))),
        ("visible(x,R) -> visible(x,G)", Or(Not(p), q)),
        ("!(visible(x,R) -> visible(x,G))", And(p, Not(q))),
        ("visible(x,R) <-> visible(x,G)", Or(And(p, q), And(Not(p), Not(q)))),
        ("!!visible(x,R)", p),
        ("visible(x,R) & true", p),
        ("visible(x,R) | true", Const(True)),
        ("F false | G true", Const(True)),
        ("true U visible(x,R)", Eventually(p)),
        ("false R visible(x,R)", Always(p)),
        ("visible(x,R) U false", Const(False)),
        ("F F visible(x,R)", Eventually(p)),
        ("X false", Const(False)),
        ("WX true", Const(True)),
        ("X true", Next(Const(True))),
        ("visible(x,R) & !visible(x,R)", Const(False)),
        ("visible(x,R) | !visible(x,R)", Or(p, Not(p))),  # not valid: None satisfies neither
    ],
)
def test_nnf_rules(text: str, expected) -> None:
    assert nnf(parse(text)) == expected


def test_long_trace_is_linear(monkeypatch) -> None:
    """Work units, not seconds: count the elements of every suffix scan evaluate_all makes."""
    scanned: list[int] = []
    for name in ("_next_index", "_suffix_any", "_suffix_all"):
        real = getattr(semantics, name)

        def counted(v, *rest, _real=real):
            scanned.append(len(v))
            return _real(v, *rest)

        monkeypatch.setattr(semantics, name, counted)
    n = 100_000
    rng = np.random.default_rng(3)
    trace = random_trace(rng, n)
    trace[-1] = {VR: False, VG: True}
    for obs in trace[:-1]:
        obs[VG] = False
    f = parse("G F visible(x,G) & (!visible(x,G) U visible(x,G)) & F (visible(x,R) U visible(x,G))")
    got = evaluate_all(f, trace)
    # a bounded number of length-n scans per subformula: linear, not quadratic, work
    assert all(k == n for k in scanned)
    assert len(scanned) <= 2 * len(subformulas(nnf(f))), len(scanned)
    assert got.all()
    assert not evaluate(parse("F G !visible(x,G) | X G !visible(x,G)"), trace)
    trace[-1][VG] = None
    assert not evaluate_all(f, trace).any()
