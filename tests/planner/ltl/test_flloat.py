"""Differential test of ``evaluate`` against flloat 0.3.0, an independent LTLf implementation.

Two modes, 2000 seeded random formulas each, two traces per formula (8000 comparisons):

* two-valued traces: the formula itself goes to flloat (its ``X`` is strong, ``WX`` weak, like
  ours; ``W`` is rewritten as ``(a U b) | G a``), each atom a flloat atom; this checks the
  NNF rewriting as well as the evaluation;
* three-valued traces: each literal of our NNF becomes a fresh flloat atom, true where the
  literal holds (positive: value True; negative: value False; None makes both false), so
  flloat's two-valued semantics applies to the NNF's meaning.
"""

from __future__ import annotations

import numpy as np
import pytest

from planner.ltl import Atom, Not, evaluate, nnf, subformulas
from tests.planner.ltl.generators import ATOMS, KEYS, fit, flloat_text, random_formula, random_trace

flloat_ltlf = pytest.importorskip("flloat.parser.ltlf")

N_FORMULAS = 2000
TRACES_PER_FORMULA = 2
ATOM_NAME = {a: f"p{i}" for i, a in enumerate(ATOMS)}


@pytest.fixture(scope="module")
def flloat_parse():
    return flloat_ltlf.LTLfParser()


def _cases(seed: int):
    rng = np.random.default_rng(seed)
    for k in range(N_FORMULAS):
        f = random_formula(rng, int(rng.integers(1, 5)))
        yield k, f, [random_trace(rng, int(rng.integers(1, 7))) for _ in range(TRACES_PER_FORMULA)]


def test_two_valued_traces_agree_with_flloat(flloat_parse) -> None:
    disagreements = []
    checked = 0
    for k, f, trs in _cases(seed=20261212):
        ff = flloat_parse(flloat_text(f, ATOM_NAME))
        for tr in trs:
            two = [{key: obs.get(key) is True for key in KEYS} for obs in tr]
            theirs = ff.truth([{ATOM_NAME[a]: o[str(a)] for a in ATOMS} for o in two], 0)
            checked += 1
            if evaluate(f, fit(f, two)) != theirs:
                disagreements.append((k, str(f), two, theirs))
    assert checked >= 4000
    assert disagreements == []


def test_three_valued_traces_agree_with_flloat_on_literals(flloat_parse) -> None:
    disagreements = []
    checked = 0
    saw_none_matter = False
    for k, f, trs in _cases(seed=7):
        g = nnf(f)
        names: dict = {}
        for node in subformulas(g):
            if isinstance(node, Atom) or (isinstance(node, Not) and isinstance(node.arg, Atom)):
                names[node] = f"l{len(names)}"
        ff = flloat_parse(flloat_text(g, names))
        for tr in trs:
            flat = []
            for obs in tr:
                row = {}
                for lit, name in names.items():
                    v = obs.get(str(lit if isinstance(lit, Atom) else lit.arg), False)
                    row[name] = v is True if isinstance(lit, Atom) else v is False
                flat.append(row)
            theirs = ff.truth(flat, 0)
            ours = evaluate(f, fit(f, tr))
            checked += 1
            if ours != theirs:
                disagreements.append((k, str(f), tr, theirs))
            # The three-valued reading must matter somewhere (a test that cannot fail is void):
            two = [{key: bool(obs.get(key)) for key in KEYS} for obs in tr]
            saw_none_matter |= evaluate(f, fit(f, two)) != ours
    assert checked >= 4000
    assert disagreements == []
    assert saw_none_matter
