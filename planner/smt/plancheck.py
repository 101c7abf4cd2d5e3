"""Pure checks of a decoded plan, shared by both encodings and the refinement loop.

``holds`` evaluates an NNF formula over the plan's step states, ``transition_safe`` the
between-steps split condition, ``exclusive_ok`` the robots' separation (definitions in
``planner.smt.problem``); ``check_plan`` combines them, ``minimise_uses`` finds which assumed
literals an optimistic plan needs, and ``finish`` turns a decoded plan into an ``Outcome``.
Nothing here imports z3.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping, Sequence

from planner.ltl.ast import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Formula,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
)
from planner.smt.problem import (
    Literal,
    Outcome,
    OutcomeStatus,
    Problem,
    State,
    Use,
    Value,
    literal_truth,
    literals,
    state_positions,
    state_source,
)


def holds(f: Formula, n: int, lit: Callable[[Atom, bool, int], bool]) -> bool:
    """Evaluate an NNF formula on positions 0..n-1, ``lit(atom, positive, i)`` giving literals.

    LTLf: X strong, WX weak, F/G/U/R over i..n-1 (as in planner.ltl.ast).
    """
    memo: dict[tuple[Formula, int], bool] = {}

    def ev(g: Formula, i: int) -> bool:
        key = (g, i)
        if key in memo:
            return memo[key]
        if isinstance(g, Const):
            v = g.value
        elif isinstance(g, Atom):
            v = lit(g, True, i)
        elif isinstance(g, Not) and isinstance(g.arg, Atom):
            v = lit(g.arg, False, i)
        elif isinstance(g, And):
            v = ev(g.left, i) and ev(g.right, i)
        elif isinstance(g, Or):
            v = ev(g.left, i) or ev(g.right, i)
        elif isinstance(g, Next):
            v = i + 1 < n and ev(g.arg, i + 1)
        elif isinstance(g, WeakNext):
            v = i + 1 >= n or ev(g.arg, i + 1)
        elif isinstance(g, Eventually):
            v = any(ev(g.arg, m) for m in range(i, n))
        elif isinstance(g, Always):
            v = all(ev(g.arg, m) for m in range(i, n))
        elif isinstance(g, Until):
            v = False
            for m in range(i, n):
                if ev(g.right, m):
                    v = True
                    break
                if not ev(g.left, m):
                    break
        elif isinstance(g, Release):
            v = True
            for m in range(i, n):
                if not ev(g.right, m):
                    v = False
                    break
                if ev(g.left, m):
                    break
        else:
            raise ValueError(f"not an NNF node: {type(g).__name__}")
        memo[key] = v
        return v

    return ev(f, 0)


def transition_safe(
    n_robots: int, lits: Sequence[Literal], val: Callable[[Literal, State], bool], *, k: int
) -> bool:
    """Whether the transition k -> k+1 satisfies the split condition (module docstring).

    ``val(literal, state)`` is the literal's truth in a state; step k+1 is state (k+1, 0).
    """
    for p in range(n_robots):
        ok = True
        for j in range(1, n_robots):
            ref = (k, 0) if j <= p else (k + 1, 0)
            if any(val(L, ref) and not val(L, (k, j)) for L in lits):
                ok = False
                break
        if ok:
            return True
    return False


def exclusive_ok(
    robots: Sequence[str],
    steps: Sequence[Mapping[str, int]],
    clashes: Callable[[int], Iterable[int]] = lambda cell: (cell,),
) -> bool:
    """No two robots in clashing cells at steps >= 1 or in an intermediate state."""
    for k in range(len(steps)):
        for i, a in enumerate(robots):
            bad = set(clashes(steps[k][a]))
            if k and any(steps[k][b] in bad for b in robots[i + 1 :]):
                return False
            if k + 1 < len(steps):
                moved = set(clashes(steps[k + 1][a]))
                if any(steps[k][b] in moved for b in robots[i + 1 :]):
                    return False
    return True


def check_plan(
    problem: Problem, steps: Sequence[Mapping[str, int]], val: Callable[[Literal, State], bool]
) -> bool:
    """Formula, (if required) safe transitions and exclusive cells on a decoded plan."""
    n = len(steps)
    if problem.exclusive and not exclusive_ok(problem.robots, steps, problem.clashes):
        return False
    if not holds(problem.formula, n, lambda a, pos, i: val((a, pos), (i, 0))):
        return False
    if problem.safe_between_steps and len(problem.robots) > 1:
        lits = literals(problem.formula)
        for k in range(n - 1):
            if not transition_safe(len(problem.robots), lits, val, k=k):
                return False
    return True


def pessimistic_truth(problem: Problem, steps: Sequence[Mapping[str, int]]):
    """Literal truth function of a decoded plan under the problem's (pessimistic) values."""
    cache: dict[tuple[Atom, tuple[int, ...]], Value] = {}

    def value(atom: Atom, state: State) -> Value:
        pos = state_positions(steps, problem.robots, state)
        rs = problem.atom_robots(atom)
        key = (atom, tuple(pos[r] for r in rs))
        if key not in cache:
            if len(rs) == 2 and problem.pair_values is not None:
                cache[key] = problem.pair_values(atom).get((pos[rs[0]], pos[rs[1]]))
            else:
                cache[key] = problem.atom_value(atom, {r: pos[r] for r in rs})
        return cache[key]

    def val(L: Literal, state: State) -> bool:
        return literal_truth(value(L[0], state), L[1])

    return val, value


def minimise_uses(
    problem: Problem,
    steps: Sequence[Mapping[str, int]],
    chosen: Mapping[tuple[Literal, State], bool],
) -> list[Use]:
    """Greedy minimal set of open (undetermined) literals that must be true for the plan.

    ``chosen`` holds the model's truth of every open literal occurrence (state-normalised: a
    single-robot atom in an intermediate state is looked up at its source step state).
    """
    base, _ = pessimistic_truth(problem, steps)
    # the true undetermined ones: a literal true under the pessimistic values never needs
    # its assumption (``val`` below reads it as true either way)
    on = {key for key, v in chosen.items() if v and not base(*key)}

    def norm(L: Literal, state: State) -> State:
        k, j = state
        if j == 0:
            return state
        src = state_source(problem, L[0], j)
        return (k, 0) if src == 0 else (k + 1, 0) if src == 1 else state

    # every (literal, state) the checks read, normalised and valued once: the greedy loop
    # below re-checks the plan once per assumed literal
    n = len(problem.robots)
    states = [(k, j) for k in range(len(steps)) for j in range(n if k + 1 < len(steps) else 1)]
    normed: dict[tuple[Literal, State], tuple[Literal, State]] = {}
    known: dict[tuple[Literal, State], bool] = {}
    for L in literals(problem.formula):
        for state in states:
            s = norm(L, state)
            normed[(L, state)] = (L, s)
            known[(L, state)] = base(L, s)

    def val(L: Literal, state: State) -> bool:
        key = (L, state)
        return known[key] or normed[key] in on

    if not check_plan(problem, steps, val):
        raise AssertionError("decoded optimistic plan does not satisfy its own encoding")
    order = sorted(on, key=lambda kv: (kv[1], str(kv[0][0]), kv[0][1]))
    _drop_greedy(order, on, lambda: check_plan(problem, steps, val))
    if problem.safe_between_steps and n > 1:  # the split condition is not monotone: a
        for key in [k for k in order if k in on]:  # last pass leaves no single key droppable
            on.discard(key)
            if not check_plan(problem, steps, val):
                on.add(key)
    out = []
    for L, state in sorted(on, key=lambda kv: (kv[1], str(kv[0][0]), kv[0][1])):
        pos = state_positions(steps, problem.robots, state)
        cells = tuple((r, pos[r]) for r in problem.atom_robots(L[0]))
        out.append(Use(state=state, atom=L[0], positive=L[1], cells=cells))
    return out


def _drop_greedy(keys: list, on: set, ok: Callable[[], bool]) -> None:
    """Drop from ``on`` each of ``keys`` in turn unless ``ok()`` then fails, as a one-by-one
    greedy pass would, testing whole runs of keys at once. The same result when ``ok`` is
    monotone in ``on`` (NNF formulas and separation are: a run whose removal keeps ``ok`` is
    removed key by key too, each test having a superset still on); about 2 log2(len) tests
    per kept key instead of one per key. For any ``ok`` (the split condition is not
    monotone), ``ok()`` holds on exit when it held on entry: a run stays dropped only when
    ``ok()`` holds without it, else ``on`` is restored before the halves are tried.
    """
    if not keys:
        return
    on.difference_update(keys)
    if ok():
        return
    on.update(keys)
    if len(keys) == 1:
        return
    mid = len(keys) // 2
    _drop_greedy(keys[:mid], on, ok)
    _drop_greedy(keys[mid:], on, ok)


def finish(
    problem: Problem,
    steps,
    chosen,
    *,
    optimistic: bool,
    K: int,
    cells_in_smt: int,
    t0: float,
) -> Outcome:
    """Self-check a decoded plan and compute the undetermined literals it relies on."""
    if optimistic:
        used = minimise_uses(problem, steps, chosen)
    else:
        val, _ = pessimistic_truth(problem, steps)
        if not check_plan(problem, steps, val):
            raise AssertionError("decoded plan violates its specification (encoder bug)")
        used = []
    return Outcome(
        status=OutcomeStatus.FOUND,
        steps=steps,
        used=used,
        horizon_tried=K,
        cells_in_smt=cells_in_smt,
        time_s=time.perf_counter() - t0,
    )
