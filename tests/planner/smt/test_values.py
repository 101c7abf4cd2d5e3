"""``planner.smt.values.Values.cells_for`` against a cell-by-cell reading of the problem."""

from __future__ import annotations

import numpy as np
import pytest

from planner.ltl.ast import Atom, Eventually
from planner.smt.problem import literal_truth
from planner.smt.values import Values
from tests.planner.smt.oracle import grid, make_problem

A = Atom("visible", "x", "A")


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("positive", [True, False])
def test_cells_for_matches_each_cell_and_keeps_layer_order(seed, positive):
    rng = np.random.default_rng(seed)
    ids, nb = grid(3, 4)
    choice = [True, False, None]
    values = {(A, c): choice[int(rng.integers(3))] for c in ids}
    shut = {c for c in ids if rng.uniform() < 0.4}  # undetermined but final ("fixed")
    p = make_problem(
        robots=["x"],
        cells={"x": ids},
        nbrs=nb,
        start={"x": 0},
        values=values,
        formula=Eventually(A),
        horizon=3,
        fixed=lambda atom, pos_, cells: cells["x"] in shut,
    )
    L = (A, positive)
    for optimistic in (False, True):
        vals = Values(p, optimistic, {"x": {c: 0 for c in ids}})
        # growing layers, as the encoder asks for them; then a shuffled one
        layers = [ids[:3], ids[:7], ids, list(rng.permutation(ids))]
        for layer in layers:
            got = vals.cells_for(L, [int(c) for c in layer])
            want = []
            for c in layer:
                v = values[(A, int(c))]
                if literal_truth(v, positive):
                    want.append((int(c), True))
                elif v is None and optimistic and int(c) not in shut:
                    want.append((int(c), False))
            assert got == want


def _greedy_case(rnd):
    """Keys, a monotone check (every clause of a positive CNF keeps one key on), and the
    one-by-one greedy pass's result."""
    keys = list(range(rnd.randint(0, 40)))
    clauses = [
        rnd.sample(keys, rnd.randint(1, min(4, len(keys)))) for _ in range(rnd.randint(0, 6))
    ] if keys else []

    def ok(on):
        return all(any(k in on for k in c) for c in clauses)

    want = set(keys)
    for k in keys:
        want.discard(k)
        if not ok(want):
            want.add(k)
    return keys, ok, want


def test_run_wise_greedy_drop_equals_the_one_by_one_pass():
    """planner.smt.plancheck._drop_greedy against the one-by-one greedy pass it replaces."""
    import random

    from planner.smt.plancheck import _drop_greedy

    rnd = random.Random(4)
    for _ in range(300):
        keys, ok, want = _greedy_case(rnd)
        got, calls = set(keys), []
        _drop_greedy(list(keys), got, lambda got=got, ok=ok, calls=calls: calls.append(1) or ok(got))
        assert got == want
        assert len(calls) <= max(1, 2 * len(want) * max(1, len(keys)).bit_length() + 1)
