"""Which robots and regions a formula mentions, and checking them against a scene."""

from __future__ import annotations

from collections.abc import Collection

from planner.core.errors import SpecSyntaxError
from planner.ltl.ast import Atom, Formula, atoms
from planner.ltl.parser import AtomSite, parse_with_sites

__all__ = ["check_names", "robots_and_regions"]


def robots_and_regions(f: Formula) -> tuple[set[str], set[str]]:
    """Names used as robots (every first argument) and as targets (every second argument).

    A second argument of ``visible`` may be a robot or a region, so the second set is "the
    names used as targets", not necessarily regions.
    """
    found = atoms(f)
    return {a.a for a in found}, {a.b for a in found}


def _problem(atom: Atom, robots: Collection[str], regions: Collection[str]) -> str | None:
    if atom.a not in robots:
        kind = "a region" if atom.a in regions else "not a robot or region of the scene"
        return f"{atom}: {atom.a!r} must be a robot, it is {kind}"
    if atom.pred == "in" and atom.b not in regions:
        kind = "a robot" if atom.b in robots else "not a robot or region of the scene"
        return f"{atom}: {atom.b!r} must be a region, it is {kind}"
    if atom.pred == "visible" and atom.b not in robots and atom.b not in regions:
        return f"{atom}: unknown name {atom.b!r} (not a robot or region of the scene)"
    return None


def check_names(
    f: Formula | str,
    robots: Collection[str],
    regions: Collection[str],
    *,
    text: str | None = None,
    file: str = "",
    field: str = "",
) -> None:
    """Reject atoms naming unknown robots/regions, ``visible(a, b)`` with ``a`` not a robot,
    and ``in(a, R)`` with ``a`` not a robot or ``R`` not a region.

    Args:
        f: the formula, or its source text.
        robots, regions: the scene's names.
        text: the source text ``f`` was parsed from; when given (or when ``f`` is a str) the
            error's column points into it, otherwise (or when ``text`` does not parse to
            ``f``) into ``str(f)``; the error's ``formula`` is the text the column refers to.
        file, field: copied into the error.

    Raises:
        SpecSyntaxError: for the first offending atom in source order, with the column of the
            atom's predicate.
    """
    if isinstance(f, str):
        text = f
    source = text if text is not None else str(f)
    formula, sites = parse_with_sites(source, file=file, field=field)
    if not isinstance(f, str) and formula != f:  # text was not f's source: use f's own text
        source = str(f)
        formula, sites = parse_with_sites(source, file=file, field=field)
    site: AtomSite
    for site in sites:
        what = _problem(site.atom, robots, regions)
        if what is not None:
            raise SpecSyntaxError(what, formula=source, column=site.column, file=file, field=field)
