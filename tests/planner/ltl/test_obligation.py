"""Progression through a partial trace (``planner.ltl.obligation``), the requirement a replan
plans for: for every trace u and non-empty continuation v, f holds on u + v exactly when the
progressed formula holds on v. Truth: the evaluator (``planner.ltl.semantics``), the textbook
reference semantics of ``generators.ref_holds`` and the independent ``flloat`` library.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.ltl import Const, Monitor, evaluate, parse, to_text
from planner.ltl.obligation import obligation, progress
from planner.ltl.obligation import progress as _progress
from tests.planner.ltl.generators import (
    ATOMS,
    fit,
    flloat_text,
    random_formula,
    random_trace,
    ref_holds,
)

flloat_ltlf = pytest.importorskip("flloat.parser.ltlf")

A, B = "in(x,A)", "in(x,B)"
FORMULAS = [
    "in(x,A) U in(x,B)",
    "G in(x,A)",
    "F in(x,B)",
    "X in(x,B)",
    "X X in(x,A)",
    "G (in(x,A) -> X in(x,B))",
    "F (in(x,A) & X in(x,B))",
    "(F in(x,A)) U in(x,B)",
    "G F in(x,B) & (in(x,A) U in(x,B))",
    "!in(x,A) U (in(x,B) & X G !in(x,A))",
]
VALUES = (True, False, None)


def _all_traces(n: int):
    for vals in itertools.product(itertools.product(VALUES, repeat=2), repeat=n):
        yield [{A: a, B: b} for a, b in vals]


def _holds(f, v):
    return evaluate(f, fit(f, v)) if not isinstance(f, Const) else f.value


@pytest.mark.parametrize("text", FORMULAS)
def test_progression_of_u_g_f_x_agrees_with_the_evaluator(text: str) -> None:
    # every three-valued trace of 1..3 ticks, split at every point with a non-empty rest
    f = parse(text)
    template = Monitor(f)  # progress(f, u) is a fresh monitor fed u: here fed tick by tick
    checked = 0
    for n in (1, 2, 3):
        for tr in _all_traces(n):
            whole = evaluate(f, fit(f, tr))
            assert whole == ref_holds(f, tr)
            m = template.copy()
            for k in range(n):
                g = obligation(m)
                assert _holds(g, tr[k:]) == whole, (text, tr, k, to_text(g))
                m.step(fit(f, tr[k : k + 1])[0])
                checked += 1
    assert checked == sum(n * 9**n for n in (1, 2, 3))


def test_progression_by_hand() -> None:
    # worked examples: the obligation read off by hand from the operators' expansions
    t, f_ = {A: True, B: False}, {A: False, B: False}

    def progress(f, u):  # the trace keyed by the formula's atoms, as the monitor requires
        return _progress(f, fit(f, u))
    assert progress(parse("in(x,A) U in(x,B)"), [t, t]) == parse("in(x,A) U in(x,B)")
    assert progress(parse("in(x,A) U in(x,B)"), [f_]) == Const(False)  # neither: U failed
    assert progress(parse("G in(x,A)"), [t, t]) == parse("G in(x,A)")
    assert progress(parse("G in(x,A)"), [f_]) == Const(False)
    assert progress(parse("F in(x,B)"), [{A: True, B: True}]) == Const(True)
    assert progress(parse("F in(x,B)"), [t]) == parse("F in(x,B)")
    assert progress(parse("X in(x,B)"), [f_]) == parse(B)  # X moves the obligation one tick
    assert progress(parse("X X in(x,B)"), [f_]) == parse("X in(x,B)")
    assert progress(parse("X in(x,B)"), []) == parse("X in(x,B)")  # nothing read yet


def test_obligation_of_a_running_monitor_is_its_verdict_when_permanent() -> None:
    m = Monitor(parse("G !in(x,A) & F in(x,B)"))
    m.step({A: False, B: False})
    assert obligation(m) == parse("G !in(x,A) & F in(x,B)")
    m.step({A: True, B: False})  # G !A broken: VIOLATED for good
    assert obligation(m) == Const(False)
    m2 = Monitor(parse("F in(x,B)"))
    m2.step({B: True})
    assert obligation(m2) == Const(True)


def test_progressed_formula_agrees_with_flloat() -> None:
    # flloat judges both sides: f on u + v, and the progressed formula (as flloat text) on v
    parser = flloat_ltlf.LTLfParser()
    name = {a: f"p{i}" for i, a in enumerate(ATOMS)}
    rng = np.random.default_rng(16)
    checked = 0
    for _ in range(300):
        f = random_formula(rng, int(rng.integers(1, 4)))
        tr = fit(f, random_trace(rng, int(rng.integers(2, 7)), three_valued=False))
        k = int(rng.integers(0, len(tr)))
        g = progress(f, tr[:k])

        def truth(h, obs):
            return parser(flloat_text(h, name)).truth(
                [{name[a]: o.get(str(a), False) for a in ATOMS} for o in obs], 0
            )

        assert truth(g, tr[k:]) == truth(f, tr), (str(f), k, to_text(g))
        checked += 1
    assert checked == 300
