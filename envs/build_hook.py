"""Build step: add ``parkrangers-gymnasium.pth`` to the wheel (see :mod:`envs.gymnasium_hook`).

setuptools loads this file by path for ``[tool.setuptools.cmdclass] build_py`` (it does not
import the ``envs`` package, so the build needs nothing but setuptools). The ``.pth`` line runs
the hook's source under the module name ``parkrangers_gymnasium_hook``; for an editable install
it goes to the editable wheel too, so ``make test``'s venv behaves like ``pip install .``.
"""

from __future__ import annotations

from pathlib import Path

from setuptools.command.build_py import build_py

PTH_NAME = "parkrangers-gymnasium.pth"
HOOK = Path(__file__).with_name("gymnasium_hook.py")


def pth_line(source: str) -> str:
    """The single ``import`` line a ``.pth`` file may execute: the hook's source, run once."""
    return (
        "import sys; exec(compile("
        f"{source!r}, {str(HOOK.name)!r}, 'exec'), {{'__name__': 'parkrangers_gymnasium_hook'}})\n"
    )


class BuildPy(build_py):
    """``build_py`` that also writes :data:`PTH_NAME` at the root of the wheel."""

    def run(self) -> None:  # noqa: D102 - setuptools command
        super().run()
        root = Path(self.build_lib)
        if getattr(self, "editable_mode", False):  # editable wheels are filled from install_lib
            root = Path(self.get_finalized_command("install").install_lib)
        root.mkdir(parents=True, exist_ok=True)
        (root / PTH_NAME).write_text(pth_line(HOOK.read_text(encoding="utf-8")), encoding="utf-8")
        self._pth = str(root / PTH_NAME)

    def get_outputs(self, include_bytecode: bool = True) -> list[str]:  # noqa: D102
        extra = [self._pth] if getattr(self, "_pth", None) else []
        return [*super().get_outputs(include_bytecode), *extra]
