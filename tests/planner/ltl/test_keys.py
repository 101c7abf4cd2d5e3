"""Atom keys of observations: whitespace does not matter; unknown or missing atoms are errors."""

from __future__ import annotations

import numpy as np
import pytest

from planner.core.errors import AtomKeyError
from planner.ltl import Monitor, Verdict, evaluate, parse
from tests.planner.ltl.generators import ATOMS, fit, flloat_text, random_formula, random_trace

flloat_ltlf = pytest.importorskip("flloat.parser.ltlf")


def test_the_issue_example_is_false_not_silently_true() -> None:
    # The drone is seen at the only tick: "never seen" must be false, however the key is spaced.
    f = parse("G !visible(x, R)")
    assert evaluate(f, [{"visible(x, R)": True}]) is False
    assert evaluate(f, [{"visible(x,R)": True}]) is False
    assert evaluate(f, [{" visible ( x ,\tR ) ": True}]) is False
    assert evaluate(f, [{"visible(x, R)": False}]) is True


@pytest.mark.parametrize(
    ("obs", "named"),
    [
        ({"visible(x,Q)": True}, "visible(x,Q)"),  # misspelt region
        ({"visbile(x, R)": False}, "visbile(x, R)"),  # misspelt predicate
        ({}, "visible(x,R)"),  # missing atom
        ({"visible(x,R)": False, "visible(x, R)": True}, "visible(x, R)"),  # given twice
    ],
)
def test_unknown_missing_or_repeated_keys_raise_naming_the_key(obs, named) -> None:
    f = parse("G !visible(x, R)")
    with pytest.raises(AtomKeyError) as ev:
        evaluate(f, [{"visible(x,R)": False}, obs])
    assert isinstance(ev.value, ValueError)
    assert ev.value.key == named and repr(named) in str(ev.value)
    assert "trace[1]" in str(ev.value)
    m = Monitor(f)
    with pytest.raises(AtomKeyError, match=r"tick 0") as ev:
        m.step(obs)
    assert ev.value.key == named
    assert m.ticks == 0  # the bad observation was not consumed


def test_monitor_reads_spaced_keys_like_canonical_ones() -> None:
    f = parse("G !visible(x,R) & F visible(x,G)")
    spaced, canon = Monitor(f), Monitor(f)
    for vr, vg in [(False, None), (False, True), (None, True)]:
        a = spaced.step({"visible(x, R)": vr, "visible( x , G )": vg})
        b = canon.step({"visible(x,R)": vr, "visible(x,G)": vg})
        assert a == b
    assert spaced.verdict == Verdict.VIOLATED and spaced.decided_at == 2


def _spaced(key: str, rng: np.random.Generator) -> str:
    out = []
    for ch in key:
        out.append(ch)
        if ch in "(,)" and rng.random() < 0.7:
            out.append(" " * int(rng.integers(1, 3)))
    return " " * int(rng.integers(0, 2)) + "".join(out)


def test_spaced_keys_agree_with_flloat() -> None:
    # flloat (independent LTLf) on the two-valued trace; ours on the same trace, keys re-spaced.
    parser = flloat_ltlf.LTLfParser()
    name = {a: f"p{i}" for i, a in enumerate(ATOMS)}
    rng = np.random.default_rng(14)
    checked = 0
    for _ in range(300):
        f = random_formula(rng, int(rng.integers(1, 4)))
        tr = fit(f, random_trace(rng, int(rng.integers(1, 6)), three_valued=False))
        theirs = parser(flloat_text(f, name)).truth(
            [{name[a]: o.get(str(a), False) for a in ATOMS} for o in tr], 0
        )
        spaced = [{_spaced(k, rng): v for k, v in o.items()} for o in tr]
        assert evaluate(f, spaced) == theirs, (str(f), spaced)
        checked += 1
    assert checked == 300
