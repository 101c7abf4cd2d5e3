"""Finite-trace LTL over three-valued visibility atoms: parser, NNF, semantics, monitor.

``parse`` reads Spot's syntax, ``nnf`` defines the meaning (a positive literal needs the atom
true, a negative literal needs it false), ``evaluate`` checks a finite trace and ``Monitor``
gives LTL3-style runtime verdicts. See ``docs/ltl.md``.
"""

from planner.core.errors import SpecSyntaxError
from planner.ltl.ast import (
    ATOM_PREDICATES,
    Always,
    And,
    Atom,
    Const,
    Eventually,
    Formula,
    Iff,
    Implies,
    Next,
    Not,
    Or,
    Release,
    Until,
    WeakNext,
    WeakUntil,
    atoms,
    subformulas,
    to_text,
)
from planner.ltl.monitor import Monitor, Verdict
from planner.ltl.names import check_names, robots_and_regions
from planner.ltl.nnf import is_nnf, nnf
from planner.ltl.parser import AtomSite, parse, parse_with_sites
from planner.ltl.semantics import evaluate, evaluate_all

__all__ = [
    "ATOM_PREDICATES",
    "Always",
    "And",
    "Atom",
    "AtomSite",
    "Const",
    "Eventually",
    "Formula",
    "Iff",
    "Implies",
    "Monitor",
    "Next",
    "Not",
    "Or",
    "Release",
    "SpecSyntaxError",
    "Until",
    "Verdict",
    "WeakNext",
    "WeakUntil",
    "atoms",
    "check_names",
    "evaluate",
    "evaluate_all",
    "is_nnf",
    "nnf",
    "parse",
    "parse_with_sites",
    "robots_and_regions",
    "subformulas",
    "to_text",
]
