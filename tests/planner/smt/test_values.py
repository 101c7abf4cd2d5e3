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
