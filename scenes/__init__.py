"""The scene files shipped with parkrangers, installed as package data.

``pip install .`` puts this folder's ``*.toml`` files next to this module, so the shipped
scenes are found from any working directory (``parkrangers bench``, the Gymnasium default
scene): ``scenes.shipped("wildlife_count.toml")``.
"""

from __future__ import annotations

from pathlib import Path

FOLDER = Path(__file__).resolve().parent
WILDLIFE = "wildlife_count.toml"
SURVEY = "industrial_survey.toml"


def shipped(name: str) -> Path:
    """The path of the shipped scene file ``name`` (it exists in any complete install)."""
    return FOLDER / name
