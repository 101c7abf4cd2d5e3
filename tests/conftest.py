"""Shared test configuration: deterministic hypothesis, repository paths, clean environment."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from tests.paths import REPO, SCENES

settings.register_profile(
    "default", derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

# A user's RERUN=off must not silently disable the recordings the tests read back.
os.environ.pop("RERUN", None)
os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session")
def repo() -> Path:
    """The repository root."""
    return REPO


@pytest.fixture(scope="session")
def scenes_dir() -> Path:
    """The shipped scenes."""
    return SCENES
