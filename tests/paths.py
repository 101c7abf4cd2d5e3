"""Folders the tests read: the repository, the shipped scenes, the golden corpus, test data."""

from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SCENES = REPO / "scenes"
GOLDEN = REPO / "tests" / "golden"
DATA = REPO / "tests" / "data"
EXECUTION_DATA = REPO / "tests" / "execution" / "data"

# Subprocesses of the tests (the CLI, make) get this long before they count as hung: a guard
# against a hang, never a performance bound (a loaded machine must not fail a test).
HANG_S = 3600
