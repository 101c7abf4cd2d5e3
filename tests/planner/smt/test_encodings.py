"""Both SMT encodings (the linear one on both back ends) against a brute-force oracle on
hand-built grid problems."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from planner.ltl.ast import Always, And, Atom, Eventually, Next, Not, Or, Release, Until
from planner.smt import solve as smt_solve
from tests.planner.smt.oracle import (
    brute_shortest,
    executed_ok,
    flloat_holds,
    grid,
    make_problem,
    nnf_literals,
    random_formula,
    true_lits,
)

ENCODINGS = ("linear", "linear-z3", "paper")  # linear: CaDiCaL; linear-z3: the same on Z3


def solve(problem, *, encoding="linear", **kw):
    """planner.smt.solve, with ``linear-z3`` for the linear encoding on the Z3 back end."""
    if encoding == "linear-z3":
        return smt_solve(problem, encoding="linear", solver="z3", **kw)
    return smt_solve(problem, encoding=encoding, **kw)
A, B = Atom("visible", "x", "A"), Atom("visible", "x", "B")
IN = Atom("in", "x", "R")
VXY = Atom("visible", "x", "y")


def check_found_plan(problem, steps, K):
    """A decoded plan: length, start, mobility, formula (flloat), execution rule."""
    assert len(steps) == K + 1
    for r in problem.robots:
        assert steps[0][r] in problem.starts(r)
        for k in range(K):
            a, b = steps[k][r], steps[k + 1][r]
            assert b in problem.cells[r]
            assert a == b or b in problem.neighbors(a)
    lits = nnf_literals(problem.formula)
    trace = [true_lits(problem, s, lits) for s in steps]
    assert flloat_holds(problem.formula, trace, lits)
    if problem.safe_between_steps:
        assert executed_ok(problem, steps, lits)


def random_single(seed: int):
    rng = np.random.default_rng(seed)
    ids, nb = grid(3, 3)
    values = {}
    for atom in (A, B, IN):
        for c in ids:
            values[(atom, c)] = [True, False, None][int(rng.integers(3))]
    f = random_formula(rng, [A, B, IN], 3)
    return make_problem(
        robots=["x"], cells={"x": ids}, nbrs=nb, start={"x": 4}, values=values, formula=f, horizon=4
    )


def random_pair(seed: int):
    rng = np.random.default_rng(seed)
    xs, nbx = grid(1, 3)
    ys, nby = grid(1, 3, offset=10)
    nb = {**nbx, **nby}
    AY = Atom("visible", "y", "A")
    values = {
        (atom, c): [True, False, None][int(rng.integers(3))]
        for atom, cs in ((A, xs), (AY, ys))
        for c in cs
    }
    pair = {(VXY, c1, c2): [True, False, None][int(rng.integers(3))] for c1 in xs for c2 in ys}
    f = random_formula(rng, [A, AY, VXY], 3)
    return make_problem(
        robots=["x", "y"],
        cells={"x": xs, "y": ys},
        nbrs=nb,
        start={"x": 0, "y": 12},
        values=values,
        pair=pair,
        formula=f,
        horizon=3,
    )


@pytest.mark.parametrize("seed", range(60))
def test_single_robot_matches_brute_force(seed):
    problem = random_single(seed)
    want = brute_shortest(problem)
    for enc in ENCODINGS:
        out = solve(problem, encoding=enc)
        if want is None:
            assert out.status == "infeasible", (enc, problem.formula)
        else:
            assert out.status == "found", (enc, problem.formula)
            assert out.horizon_tried == want  # shortest
            check_found_plan(problem, out.steps, want)


def random_shared(seed: int):
    """Two robots on one 2x2 grid (they may block each other)."""
    rng = np.random.default_rng(seed)
    ids, nb = grid(2, 2)
    AY = Atom("visible", "y", "A")
    values = {(atom, c): [True, False, None][int(rng.integers(3))] for atom in (A, AY) for c in ids}
    pair = {(VXY, c1, c2): [True, False, None][int(rng.integers(3))] for c1 in ids for c2 in ids}
    f = random_formula(rng, [A, AY, VXY], 2)
    return make_problem(
        robots=["x", "y"],
        cells={"x": ids, "y": ids},
        nbrs=nb,
        start={"x": 0, "y": int(rng.integers(4))},
        values=values,
        pair=pair,
        formula=f,
        horizon=3,
    )


@pytest.mark.parametrize("seed", range(25))
def test_robots_sharing_cells_match_brute_force(seed):
    problem = random_shared(seed)
    want = brute_shortest(problem)
    for enc in ENCODINGS:
        out = solve(problem, encoding=enc)
        assert (out.status == "found") == (want is not None), (enc, problem.formula)
        if want is not None:
            assert out.horizon_tried == want
            check_found_plan(problem, out.steps, want)


@pytest.mark.parametrize("enc", ENCODINGS)
def test_robots_cannot_pass_each_other_in_a_corridor(enc):
    ids, nb = grid(1, 3)
    IX, IY = Atom("in", "x", "R"), Atom("in", "y", "S")
    values = {(IX, c): c == 2 for c in ids} | {(IY, c): c == 0 for c in ids}
    kw = dict(
        robots=["x", "y"],
        cells={"x": ids, "y": ids},
        nbrs=nb,
        start={"x": 0, "y": 2},
        values=values,
        formula=Eventually(And(IX, IY)),
        horizon=6,
    )
    assert solve(make_problem(**kw), encoding=enc).status == "infeasible"
    out = solve(make_problem(**kw, exclusive=False), encoding=enc)
    assert out.status == "found" and out.horizon_tried == 2


@pytest.mark.parametrize("seed", range(40))
def test_two_robots_match_brute_force(seed):
    problem = random_pair(seed)
    want = brute_shortest(problem)
    for enc in ENCODINGS:
        out = solve(problem, encoding=enc)
        assert (out.status == "found") == (want is not None), (enc, problem.formula)
        if want is not None:
            assert out.horizon_tried == want
            check_found_plan(problem, out.steps, want)


def _decided(problem, choice):
    """The same problem with every undetermined value decided by ``choice`` (a refinement)."""
    base = problem.atom_value
    return dataclasses.replace(
        problem, atom_value=lambda a, pos: v if (v := base(a, pos)) is not None else choice(a, pos)
    )


@pytest.mark.parametrize("seed", range(40))
def test_optimistic_is_a_relaxation_and_encodings_agree(seed):
    problem = random_pair(seed) if seed % 2 else random_single(seed)
    outs = {enc: solve(problem, encoding=enc, optimistic=True) for enc in ENCODINGS}
    for enc in ENCODINGS:
        assert outs[enc].status == outs["paper"].status, enc
        assert outs[enc].horizon_tried == outs["paper"].horizon_tried, enc
    pess = solve(problem).status
    assert pess != "found" or outs["linear"].status == "found"
    rng = np.random.default_rng(seed)
    table: dict = {}
    refined = _decided(
        problem,
        lambda a, pos: table.setdefault((a, tuple(sorted(pos.items()))), bool(rng.integers(2))),
    )
    for p in (problem, refined):
        if solve(p).status == "found":
            assert outs["linear"].status == "found"
    if pess == "infeasible" and outs["linear"].status == "found":
        assert outs["linear"].used  # the relaxation only helps through undetermined values


@pytest.mark.parametrize("seed", range(30))
@pytest.mark.parametrize("enc", ["linear", "linear-z3"])
@pytest.mark.parametrize("fewest", [False, True])
def test_optimistic_uses_suffice(seed, enc, fewest):
    """Setting exactly the reported undetermined literals true makes the plan valid (flloat),
    with or without the fewest-assumption search, on both back ends."""
    problem = random_single(seed)
    out = solve(problem, encoding=enc, optimistic=True, fewest_open=fewest)
    if out.status != "found":
        assert solve(problem, encoding="paper", optimistic=True).status == out.status
        return
    assert out.horizon_tried == solve(problem, encoding="paper", optimistic=True).horizon_tried
    lits = nnf_literals(problem.formula)
    trace = [true_lits(problem, s, lits) for s in out.steps]
    for u in out.used:
        assert problem.atom_value(u.atom, dict(u.cells)) is None
        trace[u.state[0]].add((u.atom, u.positive))
    assert flloat_holds(problem.formula, trace, lits)


def _with_used(problem, steps, used, lits):
    """Per state (k, j): the literals true there once the reported ``used`` are assumed. A
    one-robot literal assumed at a step state holds in the intermediate states where its robot
    is still (j <= index) or already (j > index) in that step's cell."""
    robots = problem.robots
    extra: dict[tuple[int, int], set] = {}
    for u in used:
        k, j = u.state
        extra.setdefault((k, j), set()).add((u.atom, u.positive))
        if j or len(u.cells) != 1:
            continue
        i = robots.index(u.cells[0][0])
        for jj in range(1, len(robots)):
            if (jj <= i and k + 1 < len(steps)) or (jj > i and k > 0):
                at = (k, jj) if jj <= i else (k - 1, jj)
                extra.setdefault(at, set()).add((u.atom, u.positive))

    def at(k, j):
        pos = {r: (steps[k + 1][r] if i < j else steps[k][r]) for i, r in enumerate(robots)}
        return true_lits(problem, pos if j else steps[k], lits) | extra.get((k, j), set())

    return at


@pytest.mark.parametrize("seed", range(40))
@pytest.mark.parametrize("fewest", [False, True])
@pytest.mark.parametrize("shape", [random_pair, random_shared])
def test_optimistic_uses_suffice_for_two_robots(seed, fewest, shape):
    """Two robots, the one-robot-at-a-time rule on: the reported undetermined literals,
    assumed per state, make the formula hold (flloat) and leave a switch point at every
    transition (checked here as in the oracle's ``executed_ok``)."""
    problem = shape(seed)
    assert problem.safe_between_steps
    out = solve(problem, optimistic=True, fewest_open=fewest)
    if out.status != "found":
        return
    lits = nnf_literals(problem.formula)
    at = _with_used(problem, out.steps, out.used, lits)
    for u in out.used:
        assert problem.atom_value(u.atom, dict(u.cells)) is None
    n, R = len(out.steps), len(problem.robots)
    assert flloat_holds(problem.formula, [at(k, 0) for k in range(n)], lits)
    for k in range(n - 1):
        a, b, mids = at(k, 0), at(k + 1, 0), [at(k, j) for j in range(1, R)]
        assert any(
            all(a <= m for m in mids[:p]) and all(b <= m for m in mids[p:]) for p in range(R)
        ), (k, out.steps, out.used)


def line_pair(*, safe: bool, horizon: int):
    """x on 0-1-2, y on 10-11-12; visible(x,y) iff y is level with x or one ahead."""
    xs, nbx = grid(1, 3)
    ys, nby = grid(1, 3, offset=10)
    pair = {(VXY, i, 10 + j): (j - i in (0, 1)) for i in range(3) for j in range(3)}
    values = {(IN, 2): True, (IN, 0): False, (IN, 1): False}
    IY = Atom("in", "y", "R")
    values.update({(IY, 12): True, (IY, 10): False, (IY, 11): False})
    f = And(Always(VXY), Eventually(And(IN, IY)))
    return make_problem(
        robots=["x", "y"],
        cells={"x": xs, "y": ys},
        nbrs={**nbx, **nby},
        start={"x": 0, "y": 10},
        values=values,
        pair=pair,
        formula=f,
        horizon=horizon,
        safe=safe,
    )


@pytest.mark.parametrize("enc", ENCODINGS)
def test_simultaneous_moves_would_break_line_of_sight(enc):
    # x moves first within a step, so x may never overtake y even for a moment
    fast = solve(line_pair(safe=False, horizon=6), encoding=enc)
    assert fast.status == "found" and fast.horizon_tried == 2
    assert fast.steps[1] == {"x": 1, "y": 11}  # both at once: x passes y mid-step
    safe = solve(line_pair(safe=True, horizon=6), encoding=enc)
    # y must lead: (0,10) -> (0,11) -> (1,12) [x moves into a level position] -> (2,12)
    assert safe.status == "found" and safe.horizon_tried == 3
    assert brute_shortest(line_pair(safe=True, horizon=6)) == 3
    check_found_plan(line_pair(safe=True, horizon=6), safe.steps, 3)
    assert safe.steps[1] == {"x": 0, "y": 11}
    assert solve(line_pair(safe=True, horizon=2), encoding=enc).status == "infeasible"


@pytest.mark.parametrize("enc", ENCODINGS)
def test_single_robot_literals_are_guarded_between_steps(enc):
    # G(visible(x,A) | visible(y,B)): x sees A only at 0, y sees B only at 11 (y starts at 10);
    # swapping both in one step leaves a moment with neither
    xs, nbx = grid(1, 2)
    ys, nby = grid(1, 2, offset=10)
    BY = Atom("visible", "y", "B")
    values = {(A, 0): True, (A, 1): False, (BY, 10): False, (BY, 11): True}
    IN0 = Atom("in", "x", "R")
    values.update({(IN0, 1): True, (IN0, 0): False})
    f = And(Always(Or(A, BY)), Eventually(IN0))
    kw = dict(
        robots=["x", "y"],
        cells={"x": xs, "y": ys},
        nbrs={**nbx, **nby},
        start={"x": 0, "y": 10},
        values=values,
        formula=f,
        horizon=3,
    )
    assert solve(make_problem(**kw, safe=False), encoding=enc).horizon_tried == 1
    out = solve(make_problem(**kw, safe=True), encoding=enc)
    assert out.status == "found" and out.horizon_tried == 2
    assert out.steps[1] == {"x": 0, "y": 11}  # y first, then x


@pytest.mark.parametrize("enc", ENCODINGS)
def test_three_valued_literals(enc):
    # a PARTIAL (None) cell satisfies neither visible(x,A) nor !visible(x,A)
    ids, nb = grid(1, 3)
    values = {(A, 0): False, (A, 1): None, (A, 2): True}
    kw = dict(robots=["x"], cells={"x": ids}, nbrs=nb, start={"x": 0}, values=values)
    p = make_problem(**kw, formula=And(Always(Not(A)), Eventually(Atom("in", "x", "R"))), horizon=4)
    assert solve(p, encoding=enc).status == "infeasible"  # R undetermined everywhere
    p = make_problem(**kw, formula=Eventually(A), horizon=4)
    out = solve(p, encoding=enc)
    assert out.horizon_tried == 2 and out.steps[-1]["x"] == 2
    p = make_problem(**kw, formula=Until(Not(A), A), horizon=4)
    assert solve(p, encoding=enc).status == "infeasible"  # must cross the PARTIAL cell
    out = solve(p, encoding=enc, optimistic=True)
    # shortest optimistic plan: step into the PARTIAL cell and assume it FULL
    assert out.status == "found" and [(u.state, u.positive) for u in out.used] == [((1, 0), True)]
    p = make_problem(**kw, formula=Release(A, Not(A)), horizon=2)
    assert solve(p, encoding=enc).status == "found"
    p = make_problem(**kw, formula=Next(Next(A)), horizon=2)
    assert solve(p, encoding=enc).horizon_tried == 2
    p = make_problem(**kw, formula=Next(Next(A)), horizon=1)
    assert solve(p, encoding=enc).status == "infeasible"


@pytest.mark.parametrize("enc", ENCODINGS)
def test_fixed_undetermined_values_stay_false_optimistically(enc):
    ids, nb = grid(1, 3)
    values = {(A, 0): False, (A, 1): None, (A, 2): True}
    p = make_problem(
        robots=["x"],
        cells={"x": ids},
        nbrs=nb,
        start={"x": 0},
        values=values,
        formula=Until(Not(A), A),
        horizon=4,
        fixed=lambda a, positive, pos: pos["x"] == 1,
    )
    assert solve(p, encoding=enc, optimistic=True).status == "infeasible"


def test_unknown_encoding_rejected():
    with pytest.raises(ValueError):
        solve(random_single(0), encoding="nope")


@pytest.mark.parametrize("solver", ["sat", "z3"])
def test_encoding_stops_at_the_time_limit(solver):
    """A time limit that passes while the linear encoding is being built gives ``unknown``,
    and the encoder stops reading values at once (not after building every layer)."""
    ids, nb = grid(6, 6)
    atoms = [Atom("visible", "x", f"R{i}") for i in range(20)]
    values = {(a, c): None for a in atoms for c in ids}
    calls = []

    def counted(problem):
        inner = problem.atom_value
        return dataclasses.replace(
            problem, atom_value=lambda atom, pos: calls.append(1) or inner(atom, pos)
        )

    f = Eventually(atoms[0])
    for a in atoms[1:]:
        f = And(f, Eventually(a))
    problem = counted(
        make_problem(
            robots=["x"], cells={"x": ids}, nbrs=nb, start={"x": 0}, values=values,
            formula=f, horizon=8,
        )
    )
    full = smt_solve(problem, encoding="linear", solver=solver, optimistic=True)
    assert full.status == "found"
    n_full = len(calls)
    calls.clear()
    late = smt_solve(problem, encoding="linear", solver=solver, optimistic=True, time_limit_s=0.0)
    assert late.status == "unknown"
    assert len(calls) * 10 < n_full
