"""Progress on stderr: one live display on a terminal, one line per stage otherwise.

On a terminal a rich progress display (spinner, the stage and its latest news, a bar when the
stage knows its total, elapsed time) follows labelling, planning rounds and the flight; it is
replaced by the stage's final line when the stage ends. When stderr is a file or a pipe (CI,
logs) each stage prints one line when it starts and one final line, nothing in between, so
stdout stays machine-readable and logs stay short.

>>> # with Progress() as prog: prog.stage("planning"); prog.update("round 3"); prog.done("plan: found")
"""

from __future__ import annotations

from types import TracebackType
from typing import Any

from execution.cliutil import info, stderr_is_tty


class Progress:
    """Progress of one command's stages (use as a context manager).

    Args:
        live: show the live display; default: whether stderr is a terminal.
    """

    def __init__(self, *, live: bool | None = None) -> None:
        self.live = stderr_is_tty() if live is None else live
        self._bar: Any = None  # rich.progress.Progress while a stage is live
        self._task: Any = None
        self._name = ""

    def stage(self, name: str) -> None:
        """Start a stage (``labelling``, ``planning``, ``flying``): one line off a terminal."""
        self._close()
        self._name = name
        if not self.live:
            info(f"{name} ...")
            return
        from rich.console import Console
        from rich.progress import BarColumn, SpinnerColumn, TextColumn, TimeElapsedColumn
        from rich.progress import Progress as RichProgress

        self._bar = RichProgress(
            SpinnerColumn(),
            TextColumn("{task.description}"),
            BarColumn(),
            TimeElapsedColumn(),
            console=Console(stderr=True),
            transient=True,
        )
        self._bar.start()
        self._task = self._bar.add_task(name, total=None)

    def update(
        self, news: str, *, completed: float | None = None, total: float | None = None
    ) -> None:
        """The stage's latest news (shown live on a terminal; silent otherwise)."""
        if self._bar is None or self._task is None:
            return
        self._bar.update(
            self._task, description=f"{self._name}: {news}", completed=completed, total=total
        )

    def done(self, line: str) -> None:
        """End the stage with its final line (always printed)."""
        self._close()
        info(line)

    def _close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
            self._bar = self._task = None

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        typ: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._close()
