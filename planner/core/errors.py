"""Error types shared by every stage: one base, bad input is also a ``ValueError``.

Every message names the file, the field path and the offending value, so the command line
can print it as one line: ``parkrangers: error: <file>: <field>: <what>``.
"""

from __future__ import annotations


class ParkRangersError(Exception):
    """Base class of every error this package raises on purpose."""


class InputError(ParkRangersError, ValueError):
    """Bad user input (scene, formula, plan file, label pairs, action).

    Args:
        what: what is wrong, including the offending value.
        file: the input file ("" when not from a file).
        field: field path inside the file, e.g. ``obstacles[3].max`` ("" when none).
    """

    def __init__(self, what: str, *, file: str = "", field: str = "") -> None:
        self.what = what
        self.file = str(file)
        self.field = field
        super().__init__(self.one_line())

    def one_line(self) -> str:
        """``<file>: <field>: <what>`` with empty parts left out."""
        return ": ".join(part for part in (self.file, self.field, self.what) if part)


class ExecutorError(ParkRangersError):
    """Labels that could not be computed: a batch lost on a Ray cluster after its retries.

    No label is made up for it: the planning stops with this error (docs/scaling.md).
    """


class SceneError(InputError):
    """A scene file (or an asset it names) is malformed or inconsistent."""


class PlanFileError(InputError):
    """A plan file or label-pairs file is malformed."""


class SpecSyntaxError(InputError):
    """An LTL formula does not parse, or names an unknown robot/region.

    Args:
        what: the message.
        formula: the formula text.
        column: 0-based column of the offending character (``len(formula)`` at the end).
        file, field: as for :class:`InputError` (e.g. the scene file and ``spec.formula``).
    """

    def __init__(
        self, what: str, *, formula: str = "", column: int = 0, file: str = "", field: str = ""
    ) -> None:
        self.formula = formula
        self.column = column
        super().__init__(what, file=file, field=field)

    def one_line(self) -> str:
        base = super().one_line()
        return f"{base} (column {self.column + 1})" if self.formula else base

    def caret(self) -> str:
        """The formula and a caret under the offending column, two lines."""
        return f"    {self.formula}\n    {' ' * self.column}^"


class AtomKeyError(InputError):
    """An observation (atom values keyed by atom text) names an atom the formula does not have,
    or lacks one it has; ``key`` is the offending text as given.
    """

    def __init__(self, what: str, *, key: str) -> None:
        self.key = key
        super().__init__(what)
