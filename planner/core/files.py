"""Reading text inputs (scenes, plans, label pairs): one clear error, a UTF-8 BOM accepted."""

from __future__ import annotations

from pathlib import Path

from planner.core.errors import InputError


def read_text(path: str | Path, *, error: type[InputError] = InputError) -> str:
    """The UTF-8 text of the file at ``path`` (a leading byte-order mark is dropped).

    Raises:
        error: one line naming the file when it is a directory, missing, unreadable or not
            UTF-8 (with the byte offset).

    """
    file = str(path)
    p = Path(path)
    if p.is_dir():
        raise error("is a directory, expected a file", file=file)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise error(f"cannot read the file: {exc.strerror or exc}", file=file) from None
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(f"not UTF-8 text (byte {exc.start})", file=file) from None
