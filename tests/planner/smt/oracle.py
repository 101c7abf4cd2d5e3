"""Hand-built grid problems and an independent brute-force oracle (flloat for the formula)."""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np
from flloat.parser.ltlf import LTLfParser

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
from planner.smt import Problem

_PARSER = LTLfParser()


def grid(rows: int, cols: int, offset: int = 0):
    """Cell ids offset + r*cols + c with 4-neighbourhood."""
    ids = [offset + r * cols + c for r in range(rows) for c in range(cols)]
    nb = {}
    for r in range(rows):
        for c in range(cols):
            out = []
            for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1)):
                rr, cc = r + dr, c + dc
                if 0 <= rr < rows and 0 <= cc < cols:
                    out.append(offset + rr * cols + cc)
            nb[offset + r * cols + c] = out
    return ids, nb


def make_problem(
    *,
    robots,
    cells,
    nbrs,
    start,
    values,
    formula,
    horizon,
    pair=None,
    safe=True,
    fixed=None,
    exclusive=True,
) -> Problem:
    """values: {(atom, cell)}: value for one-robot atoms; pair: {(atom, c1, c2): value}."""
    robots = tuple(robots)

    def atom_value(atom: Atom, pos: Mapping[str, int]):
        if atom.pred == "visible" and atom.b in robots:
            return (pair or {}).get((atom, pos[atom.a], pos[atom.b]))
        return values.get((atom, pos[atom.a]))

    return Problem(
        robots=robots,
        horizon=horizon,
        formula=formula,
        start=start,
        cells=cells,
        neighbors=lambda c: nbrs.get(c, ()),
        atom_value=atom_value,
        safe_between_steps=safe,
        fixed=fixed,
        exclusive=exclusive,
    )


# ---------------------------------------------------------------------------------------------
# independent oracle


def _prop(atom: Atom, positive: bool) -> str:
    sign = "p" if positive else "n"
    return f"{sign}_{atom.pred}_{atom.a}_{atom.b}".lower()


def to_flloat(f: Formula) -> str:
    """NNF formula -> flloat text over the two props per atom (pos / neg literal)."""
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Atom):
        return _prop(f, True)
    if isinstance(f, Not):
        return _prop(f.arg, False)
    ops = {And: "&", Or: "|", Until: "U", Release: "R"}
    for cls, op in ops.items():
        if isinstance(f, cls):
            return f"({to_flloat(f.left)} {op} {to_flloat(f.right)})"
    un = {Next: "X", WeakNext: "WX", Eventually: "F", Always: "G"}
    for cls, op in un.items():
        if isinstance(f, cls):
            return f"{op}({to_flloat(f.arg)})"
    raise TypeError(f)


def flloat_holds(f: Formula, trace_lits: list[set[tuple[Atom, bool]]], all_lits) -> bool:
    trace = [{_prop(a, p): ((a, p) in lits) for (a, p) in all_lits} for lits in trace_lits]
    return bool(_PARSER(to_flloat(f)).truth(trace, 0))


def nnf_literals(f: Formula) -> set[tuple[Atom, bool]]:
    if isinstance(f, Atom):
        return {(f, True)}
    if isinstance(f, Not):
        return {(f.arg, False)}
    out: set = set()
    for c in f.children():
        out |= nnf_literals(c)
    return out


def true_lits(problem: Problem, pos: Mapping[str, int], lits) -> set:
    """Literals true in a configuration (pessimistic three-valued reading)."""
    out = set()
    for atom, positive in lits:
        if atom.pred == "visible" and atom.b in problem.robots:
            v = problem.atom_value(atom, {atom.a: pos[atom.a], atom.b: pos[atom.b]})
        else:
            v = problem.atom_value(atom, {atom.a: pos[atom.a]})
        if (v is True and positive) or (v is False and not positive):
            out.add((atom, positive))
    return out


def executed_ok(problem: Problem, path: list[dict[str, int]], lits) -> bool:
    """Independent check of the one-robot-at-a-time rule: some switch point exists."""
    robots = problem.robots
    for k in range(len(path) - 1):
        a, b = true_lits(problem, path[k], lits), true_lits(problem, path[k + 1], lits)
        mids = []
        for j in range(1, len(robots)):
            pos = {r: (path[k + 1][r] if i < j else path[k][r]) for i, r in enumerate(robots)}
            mids.append(true_lits(problem, pos, lits))
        if not any(
            all(a <= m for m in mids[:p]) and all(b <= m for m in mids[p:])
            for p in range(len(robots))
        ):
            return False
    return True


def separate(robots, path) -> bool:
    """Robots never meet: distinct cells after the start, and during one-at-a-time moves."""
    for k, s in enumerate(path):
        if k and len(set(s.values())) < len(s):
            return False
        if k + 1 < len(path):
            for j in range(1, len(robots)):
                moved = {path[k + 1][r] for r in robots[:j]}
                if moved & {s[r] for r in robots[j:]}:
                    return False
    return True


def paths(problem: Problem, robot: str, K: int):
    allowed = set(problem.cells[robot])
    out = [[s] for s in problem.starts(robot) if s in allowed]
    for _ in range(K):
        out = [p + [n] for p in out for n in [p[-1], *problem.neighbors(p[-1])] if n in allowed]
    return out


def brute_shortest(problem: Problem) -> int | None:
    """Shortest plan length by enumeration (None = none within the horizon)."""
    lits = nnf_literals(problem.formula)
    for K in range(1, problem.horizon + 1):
        per = [paths(problem, r, K) for r in problem.robots]
        for combo in itertools.product(*per):
            path = [{r: combo[i][k] for i, r in enumerate(problem.robots)} for k in range(K + 1)]
            trace = [true_lits(problem, s, lits) for s in path]
            if not flloat_holds(problem.formula, trace, lits):
                continue
            if problem.safe_between_steps and not executed_ok(problem, path, lits):
                continue
            if problem.exclusive and not separate(problem.robots, path):
                continue
            return K
    return None


def random_formula(rng: np.random.Generator, atoms: list[Atom], depth: int) -> Formula:
    if depth == 0 or rng.random() < 0.25:
        a = atoms[int(rng.integers(len(atoms)))]
        return a if rng.random() < 0.6 else Not(a)
    kind = int(rng.integers(8))
    sub = lambda: random_formula(rng, atoms, depth - 1)  # noqa: E731
    if kind == 0:
        return And(sub(), sub())
    if kind == 1:
        return Or(sub(), sub())
    if kind == 2:
        return Eventually(sub())
    if kind == 3:
        return Always(sub())
    if kind == 4:
        return Until(sub(), sub())
    if kind == 5:
        return Release(sub(), sub())
    if kind == 6:
        return Next(sub())
    return WeakNext(sub())
