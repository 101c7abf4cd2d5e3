"""Runtime monitor: agrees with ``evaluate``, permanent verdicts are sound, early ones exact."""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.ltl import Monitor as _Monitor
from planner.ltl import Verdict, parse
from planner.ltl import evaluate as _evaluate
from tests.planner.ltl.generators import (
    ATOMS,
    KEYS,
    VALUES,
    fit,
    formulas,
    random_formula,
    random_trace,
    traces,
)

VR, VG = "visible(x,R)", "visible(x,G)"
S, V, INC = Verdict.SATISFIED, Verdict.VIOLATED, Verdict.INCONCLUSIVE


def evaluate(f, trace):  # the traces below leave out atoms that are False
    return _evaluate(f, fit(f, trace))


class Monitor(_Monitor):
    """The monitor fed the same completed observations as ``evaluate`` above."""

    def step(self, obs):
        return super().step(fit(self.formula, [obs])[0] if isinstance(obs, dict) else obs)


def run(f, trace) -> list[tuple[Verdict, bool]]:
    m = Monitor(f)
    return [(m.step(obs), m.presumably) for obs in trace]


@given(formulas(max_leaves=14), traces(max_size=7))
def test_presumably_and_final_verdict_equal_evaluate(f, trace) -> None:
    m = Monitor(f)
    decided = None
    for k, obs in enumerate(trace):
        v = m.step(obs)
        assert m.ticks == k + 1
        assert m.presumably == evaluate(f, trace[: k + 1])
        if v is not INC:
            assert m.presumably == (v is S)
            if decided is None:
                decided = (k, v)
            assert (m.decided_at, v) == decided  # permanent
    assert m.finish() == (S if evaluate(f, trace) else V)
    if decided is not None:
        assert m.decided_at == decided[0]
    else:
        assert m.decided_at == len(trace) - 1


@given(formulas(max_leaves=14), traces(max_size=6), st.integers(0, 2**32 - 1))
def test_permanent_verdicts_hold_on_random_continuations(f, trace, seed) -> None:
    rng = np.random.default_rng(seed)
    m = Monitor(f)
    for k, obs in enumerate(trace):
        v = m.step(obs)
        if v is not INC:
            for _ in range(6):
                cont = random_trace(rng, int(rng.integers(0, 6)))
                assert evaluate(f, trace[: k + 1] + cont) == (v is S)
            return


@given(formulas(max_leaves=14), traces(max_size=6))
def test_inconclusive_is_exact_the_witness_flips_the_value(f, trace) -> None:
    """While INCONCLUSIVE some continuation disagrees with stopping now: the verdict was not
    reported late. The witness is checked with ``evaluate``, not with the monitor."""
    m = Monitor(f)
    for k, obs in enumerate(trace):
        if m.step(obs) is not INC:
            assert m.witness() is None
            break
        w = m.witness()
        assert w is not None and len(w) >= 1
        assert evaluate(f, trace[: k + 1] + w) != m.presumably


def test_decisions_against_exhaustive_continuations() -> None:
    """Small formulas over two atoms: a permanent verdict agrees with every continuation of up
    to 3 ticks (all 3-valued valuations), an INCONCLUSIVE one has a disagreeing continuation
    of up to 3 ticks or else a witness."""
    rng = np.random.default_rng(11)
    two = ATOMS[:2]
    valuations = [dict(zip(KEYS[:2], vs)) for vs in itertools.product(VALUES, repeat=2)]
    conts = [list(c) for n in range(1, 4) for c in itertools.product(valuations, repeat=n)]
    decided = inconclusive = 0
    for _ in range(60):
        f = random_formula(rng, 3, two)
        prefix = random_trace(rng, int(rng.integers(1, 4)), keys=KEYS[:2])
        m = Monitor(f)
        for obs in prefix:
            m.step(obs)
        values = {evaluate(f, prefix + c) for c in conts} | {evaluate(f, prefix)}
        if m.verdict is INC:
            inconclusive += 1
            assert len(values) == 2 or m.witness() is not None
        else:
            decided += 1
            assert values == {m.verdict is S}
    assert decided > 5 and inconclusive > 5


@pytest.mark.parametrize(
    ("text", "trace", "expected", "decided_at"),
    [
        ("F visible(x,G)", [{VG: None}, {VG: None}, {VG: True}], [INC, INC, S], 2),
        ("F visible(x,G)", [{VG: False}, {VG: None}], [INC, INC], None),
        ("G !visible(x,R) & F visible(x,G)", [{VR: False}, {VR: None}, {}], [INC, V, V], 1),
        ("G !visible(x,R)", [{VR: False}] * 3, [INC, INC, INC], None),
        ("X visible(x,R)", [{VR: True}, {VR: True}], [INC, S], 1),
        ("X visible(x,R)", [{VR: True}, {VR: None}], [INC, V], 1),
        ("WX false", [{}, {}], [INC, V], 1),
        ("WX visible(x,R)", [{}], [INC], None),
        # lookahead that plain progression would miss
        ("G visible(x,R) & F !visible(x,R)", [{VR: True}], [V], 0),  # unsatisfiable
        ("X X visible(x,R) & G !visible(x,R)", [{VR: False}], [V], 0),
        ("X true | WX false", [{}], [S], 0),  # valid: there is a next tick or there is not
        ("true", [{}], [S], 0),
        ("false", [{}], [V], 0),
        # three-valued atoms: p | !p is not valid
        ("visible(x,R) | !visible(x,R)", [{VR: None}], [V], 0),
        ("visible(x,R) | !visible(x,R)", [{VR: True}], [S], 0),
        ("F visible(x,R) | G !visible(x,R)", [{VR: False}] * 3, [INC, INC, INC], None),
        ("visible(x,R) U visible(x,G)", [{VR: True}, {VR: None}], [INC, V], 1),
        ("visible(x,R) R visible(x,G)", [{VG: True}, {VG: True, VR: True}], [INC, S], 1),
        ("visible(x,R) W visible(x,G)", [{VR: True}, {VR: True}, {VG: True}], [INC, INC, S], 2),
        ("G (visible(x,R) -> X visible(x,G))", [{VR: True}, {VG: False}], [INC, V], 1),
    ],
)
def test_hand_cases(text, trace, expected, decided_at) -> None:
    m = Monitor(parse(text))
    assert [m.step(obs) for obs in trace] == expected
    assert m.decided_at == decided_at
    final = m.finish()
    assert final == (S if evaluate(parse(text), trace) else V)


def survey_formula(n_regions: int, extra: str = "") -> str:
    body = " & ".join(f"(visible(x,r{i}) | visible(y,r{i}))" for i in range(n_regions))
    return f"F ({body}){extra}"


def test_survey_formula_with_64_atoms() -> None:
    n = 32
    f = parse(survey_formula(n))
    m = Monitor(f)
    seen = dict.fromkeys((f"visible(x,r{i})" for i in range(n)), None)
    seen.update(dict.fromkeys((f"visible(y,r{i})" for i in range(n)), False))
    for i in range(n - 1):  # cover all but one region, never all at once
        obs = dict(seen)
        obs[f"visible(x,r{i})"] = True
        assert m.step(obs) is INC and not m.presumably
        w = m.witness()
        assert w is not None and evaluate(f, [obs] + w)
    assert m.step({**seen, **{f"visible(y,r{i})": True for i in range(n)}}) is S
    assert m.decided_at == n - 1


def test_survey_formula_with_mixed_polarities_stays_open() -> None:
    """One of x, y per region at a time: satisfiable, and every atom has both polarities."""
    never = " & ".join(f"(!visible(x,r{i}) | !visible(y,r{i}))" for i in range(32))
    f = parse(survey_formula(32, f" & G ({never})"))
    m = Monitor(f)
    assert m.step({}) is INC
    w = m.witness()
    assert w is not None and evaluate(f, [{}] + w)
    # work units, not seconds: 64 atoms with both polarities, yet a few thousand nodes visited
    assert m.work <= 20_000 and m.states <= 100, (m.work, m.states)


def test_conjunction_of_temporal_disjunctions_stays_small() -> None:
    """AND_r (F visible(x,r) | F visible(y,r)): a DNF of the obligation has 2^32 clauses."""
    n = 32
    f = parse(" & ".join(f"(F visible(x,r{i}) | F visible(y,r{i}))" for i in range(n)))
    m = Monitor(f)
    for i in range(n - 1):
        assert m.step({f"visible(x,r{i})": True}) is INC
    w = m.witness()
    assert w is not None and evaluate(f, [{f"visible(x,r{i})": True} for i in range(n - 1)] + w)
    assert m.step({f"visible(y,r{n - 1})": True}) is S and m.decided_at == n - 1
    # the automaton grows linearly with the regions (measured: 845 BDD nodes for 32)
    assert m.states <= 40 * n and m.work <= 50_000, (m.states, m.work)


def test_unsatisfiable_survey_is_violated_at_once() -> None:
    both = " & ".join(f"visible(x,r{i}) & visible(y,r{i})" for i in range(32))
    never = " & ".join(f"(!visible(x,r{i}) | !visible(y,r{i}))" for i in range(32))
    f = parse(f"F ({both}) & G ({never})")
    m = Monitor(f)
    assert m.step({}) is V and m.decided_at == 0
    assert m.work <= 5_000, m.work  # refuted without enumerating the 2^64 valuations
    assert not evaluate(f, [{f"visible(x,r{i})": True for i in range(32)}])


def test_budget_exhaustion_stays_inconclusive_and_sound() -> None:
    f = parse("G visible(x,R) & F !visible(x,R) | X X visible(x,G) & G !visible(x,G)")
    assert Monitor(f).step({VR: True}) is V  # with the default budget: unsatisfiable
    m = Monitor(f, budget=1)
    assert m.step({VR: True}) is INC
    assert m.witness() is None
    assert m.finish() is V


def test_copies_are_independent() -> None:
    m = Monitor(parse("F visible(x,G)"))
    m.step({VG: False})
    c1, c2 = m.copy(), copy.deepcopy(m)
    assert c1.step({VG: True}) is S
    assert c2.step({VG: None}) is INC and m.ticks == 1 and m.verdict is INC
    assert c2.finish() is V and m.step({VG: True}) is S


def test_misuse() -> None:
    m = Monitor(parse("F visible(x,G)"))
    with pytest.raises(ValueError):
        m.finish()
    with pytest.raises(TypeError):
        m.step([VG])
    m.step({})
    assert m.finish() is V
    assert m.finish() is V
    with pytest.raises(RuntimeError):
        m.step({})


def test_tick_cost_does_not_grow_with_trace_length() -> None:
    n = 32
    f = parse(survey_formula(n, " & G !visible(x,R)"))
    rng = np.random.default_rng(5)
    keys = [f"visible({r},r{i})" for r in "xy" for i in range(n)]
    ticks = 30_000
    flips = rng.integers(0, len(keys), size=ticks)
    noise = rng.random(ticks)
    m = Monitor(f, cache_size=4096)
    obs = dict.fromkeys(keys, False)
    obs[keys[0]] = None
    cost = []  # (transitions computed, search work, automaton size) after each tick
    for t in range(ticks):
        obs[keys[int(flips[t])]] = bool(noise[t] < 0.02)  # rarely true: stays undecided
        obs[VR] = False
        assert m.step(obs) is INC
        cost.append((m.transitions, m.work, m.states))
        assert len(m._cache) <= 4096
    first = cost[4999][0]
    last = cost[-1][0] - cost[-5001][0]
    assert last <= 2 * first + 10, (first, last)  # cache misses per 5000 ticks do not grow
    assert cost[-1][1:] == cost[ticks // 2][1:]  # no new search work or states late in the run


@given(formulas(max_leaves=10), traces(max_size=5), st.lists(st.integers(1, 4), min_size=5, max_size=5))
def test_unchanged_observations_read_like_any_other(f, trace, repeats) -> None:
    # each observation held for a few ticks, the repeats read with unchanged=True: every tick
    # agrees with evaluate() on the trace so far, and the last verdict with a plain monitor's
    long = [obs for obs, k in zip(trace, repeats) for _ in range(k)]
    fast, plain = Monitor(f), Monitor(f)
    for k, obs in enumerate(long):
        again = k > 0 and long[k - 1] is obs
        v = _Monitor.step(fast, fit(f, [obs])[0], unchanged=again)
        assert (v, fast.presumably, fast.ticks) == (plain.step(obs), plain.presumably, k + 1)
        assert fast.presumably == evaluate(f, long[: k + 1])
    if long:
        assert fast.finish() == plain.finish()
