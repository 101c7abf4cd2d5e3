"""The BDD manager behind monitor states: canonical and equal to truth tables."""

from __future__ import annotations

import itertools

from hypothesis import given
from hypothesis import strategies as st

from planner.ltl.bdd import FALSE, TRUE, Bdd

N_VARS = 5
EXPR = st.recursive(
    st.integers(0, N_VARS - 1) | st.sampled_from(["T", "F"]),
    lambda sub: st.tuples(st.sampled_from(["&", "|"]), sub, sub),
    max_leaves=12,
)


def truth(e, point) -> bool:
    if e == "T" or e == "F":
        return e == "T"
    if isinstance(e, int):
        return point[e]
    op, a, b = e
    return (
        (truth(a, point) and truth(b, point)) if op == "&" else (truth(a, point) or truth(b, point))
    )


def build(bdd: Bdd, e) -> int:
    if e == "T" or e == "F":
        return TRUE if e == "T" else FALSE
    if isinstance(e, int):
        return bdd.var(e)
    op, a, b = e
    fa, fb = build(bdd, a), build(bdd, b)
    return bdd.conj(fa, fb) if op == "&" else bdd.disj(fa, fb)


def value(bdd: Bdd, f: int, point) -> bool:
    while f > TRUE:
        v, lo, hi = bdd.nodes[f]
        f = hi if point[v] else lo
    return f == TRUE


POINTS = list(itertools.product([False, True], repeat=N_VARS))


@given(EXPR, EXPR)
def test_bdd_matches_truth_tables_and_is_canonical(e1, e2) -> None:
    bdd = Bdd()
    f1, f2 = build(bdd, e1), build(bdd, e2)
    for p in POINTS:
        assert value(bdd, f1, p) == truth(e1, p)
    same = all(truth(e1, p) == truth(e2, p) for p in POINTS)
    assert (f1 == f2) == same  # equal functions are equal nodes
    assert bdd.conj(f1, f2) == bdd.conj(f2, f1)
    assert bdd.disj(f1, bdd.conj(f1, f2)) == f1  # absorption
    assert bdd.support(f1) <= set(range(N_VARS))


def test_product_of_sums_stays_linear() -> None:
    bdd = Bdd()
    f = TRUE
    for i in range(40):
        f = bdd.conj(f, bdd.disj(bdd.var(2 * i), bdd.var(2 * i + 1)))
    assert bdd.size(f) == 80  # the DNF would have 2**40 clauses
