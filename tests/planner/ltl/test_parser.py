"""Parser: syntax, precedence, canonical text round trip, error columns, name checks."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from planner.core.errors import SpecSyntaxError
from planner.ltl import (
    Always,
    And,
    Atom,
    Const,
    Eventually,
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
    check_names,
    parse,
    robots_and_regions,
)
from tests.planner.ltl.generators import atoms_strategy, formulas

a, b, c, d = (Atom("visible", "x", n) for n in ("A", "B", "C", "D"))
A, B, C, D = (str(v) for v in (a, b, c, d))


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("visible(x, R)", Atom("visible", "x", "R")),
        ("  in( y ,turbine-3 ) ", Atom("in", "y", "turbine-3")),
        ("visible(x, G)", Atom("visible", "x", "G")),  # operator letters are names in atoms
        ("F visible(x,G)", Eventually(Atom("visible", "x", "G"))),
        (
            "visible(R, W) U visible(U,X)",
            Until(Atom("visible", "R", "W"), Atom("visible", "U", "X")),
        ),
        ("true", Const(True)),
        ("false", Const(False)),
        ("1 & 0", And(Const(True), Const(False))),
        (f"!{A}", Not(a)),
        (f"X {A}", Next(a)),
        (f"WX {A}", WeakNext(a)),
        (f"X({A})", Next(a)),
        (f"[] {A}", Always(a)),
        (f"<> {A}", Eventually(a)),
        (f"GF {A}", Always(Eventually(a))),  # Spot's glued unary operators
        (f"XXF{A}", Next(Next(Eventually(a)))),
        (f"!X !{A}", Not(Next(Not(a)))),
        # precedence: unary > U R W > & > | > -> > <->
        (f"F {A} U {B}", Until(Eventually(a), b)),
        (f"{A} U {B} & {C}", And(Until(a, b), c)),
        (f"{A} & {B} | {C}", Or(And(a, b), c)),
        (f"{A} | {B} & {C}", Or(a, And(b, c))),
        (f"{A} | {B} -> {C}", Implies(Or(a, b), c)),
        (f"{A} -> {B} <-> {C}", Iff(Implies(a, b), c)),
        (f"!{A} U {B}", Until(Not(a), b)),
        (f"!({A} U {B})", Not(Until(a, b))),
        # associativity
        (f"{A} U {B} U {C}", Until(a, Until(b, c))),
        (f"{A} U {B} R {C} W {D}", Until(a, Release(b, WeakUntil(c, d)))),
        (f"{A} -> {B} -> {C}", Implies(a, Implies(b, c))),
        (f"{A} <-> {B} <-> {C}", Iff(a, Iff(b, c))),
        (f"{A} & {B} & {C}", And(And(a, b), c)),
        (f"{A} && {B} || {C} || {D}", Or(Or(And(a, b), c), d)),
        (f"({A} -> {B}) -> {C}", Implies(Implies(a, b), c)),
        (f"(({A}))", a),
    ],
)
def test_parse(text: str, expected) -> None:
    assert parse(text) == expected


def test_canonical_text_has_few_parentheses_and_no_spaces_in_atoms() -> None:
    f = parse("G !visible(x, R) & F visible(x, G)")
    assert str(f) == "G !visible(x,R) & F visible(x,G)"
    assert str(parse(f"({A} & {B}) & {C}")) == f"{A} & {B} & {C}"
    assert str(parse(f"{A} & ({B} & {C})")) == f"{A} & ({B} & {C})"
    assert str(parse(f"({A} U {B}) U {C}")) == f"({A} U {B}) U {C}"
    assert str(parse(f"F ({A} U {B})")) == f"F ({A} U {B})"


@given(formulas(max_leaves=20))
def test_round_trip_of_random_trees(f) -> None:
    assert parse(str(f)) == f


@given(formulas(leaves=atoms_strategy(), max_leaves=8))
def test_round_trip_with_arbitrary_names(f) -> None:
    text = str(f)
    assert parse(text) == f
    assert " " not in "".join(str(x) for x in atoms(f))


@given(st.sampled_from(["X", "F", "G", "U", "R", "W", "WX", "true", "in", "visible", "r-1_"]))
def test_operator_words_are_names_inside_atoms(name: str) -> None:
    f = parse(f"visible({name}, {name}) U in({name},{name})")
    assert f == Until(Atom("visible", name, name), Atom("in", name, name))


def test_deep_formulas() -> None:
    f = parse("X " * 250 + A)
    assert parse(str(f)) == f
    chain = parse(" & ".join(f"visible(x,r{i})" for i in range(250)))
    assert parse(str(chain)) == chain
    with pytest.raises(SpecSyntaxError, match="nested more than"):
        parse("X " * 400 + A)


@pytest.mark.parametrize(
    ("text", "column", "fragment"),
    [
        ("", 0, "empty formula"),
        ("   ", 3, "empty formula"),
        ("()", 1, "operand is missing"),
        (f"({A} & {B}", 0, "unbalanced '('"),
        (f"F (G ({A})", 2, "unbalanced '('"),
        (f"{A})", 12, "unbalanced ')'"),
        (f"{A} & {B})) ", 27, "unbalanced ')'"),
        (f"({A} {B})", 14, "unexpected"),
        (f"{A} ^ {B}", 13, "unknown operator"),
        (f"{A} xor {B}", 13, "unknown operator 'xor'"),
        (f"{A} M {B}", 13, "unknown operator 'M'"),
        (f"{A} # {B}", 13, "'#'"),
        (f"{A} &", 14, "operand"),
        (f"& {A}", 0, "left operand"),
        (f"{A} U", 14, "operand"),
        (f"{A} {B}", 13, "after a complete formula"),
        (f"{A} F {B}", 13, "after a complete formula"),
        ("visible(x)", 0, "2 arguments"),
        ("in(x, R, S)", 0, "2 arguments"),
        ("G visible()", 2, "got 0"),
        ("seen(x, R)", 0, "unknown predicate 'seen'"),
        ("G foo", 2, "unexpected name 'foo'"),
        ("visible(x, R", 7, "unclosed"),
        ("visible(x R)", 10, "expected ',' or ')'"),
        ("visible(x, 3R)", 11, "expected a name"),
        ("visible(x,)", 10, "expected a name"),
        ("F visible(x, R) -> ", 19, "operand"),
    ],
)
def test_syntax_errors_carry_the_column(text: str, column: int, fragment: str) -> None:
    with pytest.raises(SpecSyntaxError) as info:
        parse(text, file="scene.toml", field="spec.formula")
    err = info.value
    assert err.column == column, (err.column, str(err))
    assert fragment in err.what
    assert err.formula == text
    assert err.file == "scene.toml" and err.field == "spec.formula"
    assert err.caret().splitlines()[1] == "    " + " " * column + "^"
    assert isinstance(err, ValueError)


def test_robots_and_regions() -> None:
    f = parse("G !visible(x, R) & F (visible(x, y) & in(y, G))")
    assert robots_and_regions(f) == ({"x", "y"}, {"R", "y", "G"})
    assert atoms(f) == {Atom("visible", "x", "R"), Atom("visible", "x", "y"), Atom("in", "y", "G")}


ROBOTS, REGIONS = {"x", "y"}, {"R", "G"}


def test_check_names_accepts_a_good_formula() -> None:
    text = "G !visible(x, R) & F (visible(x, y) & in(y, G))"
    check_names(parse(text), ROBOTS, REGIONS, text=text)
    check_names(text, ROBOTS, REGIONS)


@pytest.mark.parametrize(
    ("text", "column", "fragment"),
    [
        ("G !visible(x, R) & F visible(z, G)", 21, "'z' must be a robot"),
        ("F visible(R, x)", 2, "'R' must be a robot, it is a region"),
        ("F visible(x,  Q)", 2, "unknown name 'Q'"),
        ("visible(x,R) U in(x, y)", 15, "'y' must be a region, it is a robot"),
        ("in(x,R) | in(x, Nowhere)", 10, "'Nowhere' must be a region"),
    ],
)
def test_check_names_reports_the_atom_column(text: str, column: int, fragment: str) -> None:
    for f in (text, parse(text)):
        with pytest.raises(SpecSyntaxError) as info:
            check_names(f, ROBOTS, REGIONS, text=text, file="s.toml", field="spec.formula")
        assert info.value.column == column
        assert fragment in info.value.what
        assert info.value.formula == text
        assert info.value.file == "s.toml"


def test_check_names_without_source_points_into_canonical_text() -> None:
    f = parse("F   visible(x,   Q)")
    with pytest.raises(SpecSyntaxError) as info:
        check_names(f, ROBOTS, REGIONS)
    assert info.value.formula == "F visible(x,Q)"
    assert info.value.column == 2
    # a text that is not f's source is ignored rather than trusted
    with pytest.raises(SpecSyntaxError) as info:
        check_names(f, ROBOTS, REGIONS, text="G visible(x, R)")
    assert info.value.formula == "F visible(x,Q)"
