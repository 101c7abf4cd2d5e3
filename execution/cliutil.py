"""Helpers shared by the subcommands: output paths checked up front, atomic output files and
sets of files, JSON input, status lines on stderr.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Any

from planner.core.errors import InputError, PlanFileError
from planner.core.files import read_text


def check_output(path: str | Path, *, field: str, make_parent: bool = False) -> Path:
    """Check, before any work, that ``path`` can be written as a file; returns it as a Path.

    Args:
        path: the output file.
        field: the option that named it (``--out``), for the message.
        make_parent: a missing parent folder will be created when writing (default
            locations such as ``recordings/``): check its nearest existing ancestor instead;
            otherwise a missing folder is an error.

    Raises:
        InputError: ``<path>: <field>: <what>`` when the path is a directory, its folder is
            missing or not a folder, or nothing can be created there (tried for real: a
            temporary file is made and removed, so permissions, read-only file systems and
            the like are all caught).
    """
    p = Path(path)
    file = str(path)
    if p.is_dir():
        raise InputError("is a directory, expected a file name", file=file, field=field)
    parent = p.parent
    if not parent.exists():
        if not make_parent:
            raise InputError(f"folder {str(parent)!r} does not exist", file=file, field=field)
        while not parent.exists():  # created when the outputs are written; test its ancestor
            parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"{str(parent)!r} is not a folder", file=file, field=field)
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError("exists and is not writable", file=file, field=field)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", dir=parent)
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InputError(
            f"cannot write here: {exc.strerror or exc}", file=file, field=field
        ) from None
    return p


class OutputSet:
    """The output files of one command, published together or not at all.

    Each file is first written to a temporary sibling (:meth:`temp`, :meth:`write`);
    :meth:`commit` renames them all into place at the end. When anything fails before that,
    the ``with`` block removes every temporary file, so no partial set of outputs is left
    (an earlier run's files stay as they were).

    >>> # with OutputSet() as outs: outs.write(report, text); record(outs.temp(rrd)); outs.commit()
    """

    def __init__(self) -> None:
        self._staged: list[tuple[Path, Path]] = []

    def temp(self, path: str | Path) -> Path:
        """A fresh temporary file next to ``path`` (same suffix), renamed to it on commit."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)  # a default folder such as recordings/
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=path.suffix, dir=path.parent)
        os.close(fd)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs are ordinary files
        self._staged.append((Path(tmp), path))
        return Path(tmp)

    def write(self, path: str | Path, data: str | bytes) -> None:
        """Stage ``data`` for ``path``."""
        tmp = self.temp(path)
        if isinstance(data, bytes):
            tmp.write_bytes(data)
        else:
            tmp.write_text(data, encoding="utf-8")

    def commit(self) -> None:
        """Rename every staged file into place."""
        for tmp, path in self._staged:
            os.replace(tmp, path)
        self._staged = []

    def discard(self) -> None:
        """Remove every staged temporary file."""
        for tmp, _ in self._staged:
            tmp.unlink(missing_ok=True)
        self._staged = []

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.discard()


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = "wb" if isinstance(data, bytes) else "w"
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; outputs are ordinary files
        with os.fdopen(fd, mode) as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def read_json(path: str | Path) -> Any:
    """The JSON value in a file; ``PlanFileError`` (one line naming the file) when the file is
    unreadable, not UTF-8 or not JSON.
    """
    file = str(path)
    text = read_text(path, error=PlanFileError)  # a directory, unreadable, not UTF-8; BOM ok
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFileError(
            f"invalid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})", file=file
        ) from None


def write_json(path: str | Path, obj: Any) -> None:
    """Write ``obj`` as indented JSON, atomically."""
    write_atomic(path, json.dumps(obj, indent=2) + "\n")


def stderr_is_tty() -> bool:
    """Whether stderr is a terminal (progress bars) rather than a file or pipe (lines)."""
    return sys.stderr.isatty()


def info(msg: str) -> None:
    """One progress/status line on stderr (stdout stays machine-readable)."""
    print(msg, file=sys.stderr, flush=True)
