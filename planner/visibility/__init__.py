"""Algorithm 1 (paper §4.2): FULL / OCCLUDED / PARTIAL / UNKNOWN labels between two boxes.

Two methods: ``fast`` (default; :mod:`planner.visibility.fast`) and ``paper`` (Algorithm 1 as
written; :mod:`planner.visibility.paper`). Both are sound: FULL only with conv(A ∪ B) proven
free, OCCLUDED only with a proof, PARTIAL only with a verified free and a verified blocked
segment; everything else is UNKNOWN. Entry points: :mod:`planner.visibility.labelling` (one
pair, re-verification) and :mod:`planner.visibility.executor` (many pairs over the local process
pool, :mod:`planner.visibility.pool`, or Ray tasks, :mod:`planner.visibility.ray_pool`).

>>> from planner.visibility import Status
>>> Status("FULL") is Status.FULL
True
"""

from planner.visibility.context import Context, context
from planner.visibility.executor import label_pairs
from planner.visibility.labelling import METHODS, label_pair, verify_label
from planner.visibility.labels import Label, Status

__all__ = [
    "METHODS",
    "Context",
    "Label",
    "Status",
    "context",
    "label_pair",
    "label_pairs",
    "verify_label",
]
