"""Visibility labels between two boxes: the status, the test that decided it and its witnesses."""

from __future__ import annotations

import enum
from dataclasses import dataclass

Segment = tuple[tuple[float, ...], tuple[float, ...]]


class Status(enum.StrEnum):
    """Visibility between two sets (paper §4.1): FULL, OCCLUDED, PARTIAL or UNKNOWN."""

    FULL = "FULL"
    OCCLUDED = "OCCLUDED"
    PARTIAL = "PARTIAL"
    UNKNOWN = "UNKNOWN"

    def __str__(self) -> str:
        return self.value


def _segment(value, name: str) -> Segment | None:
    if value is None:
        return None
    try:
        p, q = value
        seg = (tuple(float(v) for v in p), tuple(float(v) for v in q))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected [[x, y(, z)], [x, y(, z)]], got {value!r}") from exc
    if len(seg[0]) != len(seg[1]) or len(seg[0]) not in (2, 3):
        raise ValueError(f"{name}: endpoints need 2 or 3 coordinates each, got {value!r}")
    return seg


@dataclass(frozen=True, slots=True, kw_only=True)
class Label:
    """The visibility label of a pair of boxes.

    Attributes:
        status: the three-valued-plus-unknown status.
        proof: the test that decided it: ``hull``, ``inside``, ``convex-occluder``,
            ``shell-crossing``, ``curtain``, ``parity``, ``split``, ``witness``, ``bsp-graph``, ``lp``, ``nlp``, ``inherited``,
            ``none`` (UNKNOWN) ...
        free_segment: for PARTIAL, a verified free segment (a point of A, a point of B) in scene
            dimensions; otherwise None.
        blocked_segment: for PARTIAL, a verified blocked segment; otherwise None.
        tests: number of elementary tests spent (hull tests, occluder tests, witness batches,
            verifications, LP/NLP solves...), the paper's "label tests".
    """

    status: Status
    proof: str
    free_segment: Segment | None = None
    blocked_segment: Segment | None = None
    tests: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))
        object.__setattr__(self, "free_segment", _segment(self.free_segment, "free_segment"))
        object.__setattr__(
            self, "blocked_segment", _segment(self.blocked_segment, "blocked_segment")
        )
        if self.status is Status.PARTIAL and (
            self.free_segment is None or self.blocked_segment is None
        ):
            raise ValueError("a PARTIAL label needs a free_segment and a blocked_segment")
        if self.status is not Status.PARTIAL and (
            self.free_segment is not None or self.blocked_segment is not None
        ):
            raise ValueError(f"only PARTIAL labels carry witness segments, got {self.status}")
        if not isinstance(self.proof, str) or not self.proof:
            raise ValueError(f"proof must be a non-empty string, got {self.proof!r}")
        if int(self.tests) < 0:
            raise ValueError(f"tests must be >= 0, got {self.tests}")

    @property
    def decided(self) -> bool:
        """FULL or OCCLUDED: inherited by every sub-pair (Proposition 2)."""
        return self.status in (Status.FULL, Status.OCCLUDED)

    def with_tests(self, tests: int) -> Label:
        return Label(
            status=self.status,
            proof=self.proof,
            free_segment=self.free_segment,
            blocked_segment=self.blocked_segment,
            tests=tests,
        )

    def to_json(self) -> dict:
        """``{"status", "proof", "free_segment"?, "blocked_segment"?}`` (PAIRS/LABELS.json)."""
        out: dict = {"status": self.status.value, "proof": self.proof}
        if self.free_segment is not None:
            out["free_segment"] = [list(self.free_segment[0]), list(self.free_segment[1])]
        if self.blocked_segment is not None:
            out["blocked_segment"] = [list(self.blocked_segment[0]), list(self.blocked_segment[1])]
        return out

    @classmethod
    def from_json(cls, obj: dict) -> Label:
        """Inverse of :meth:`to_json` (``tests`` is optional and defaults to 0)."""
        if not isinstance(obj, dict):
            raise ValueError(f"label: expected an object, got {obj!r}")
        try:
            status = Status(obj["status"])
        except (KeyError, ValueError) as exc:
            raise ValueError(
                f"status: expected FULL|OCCLUDED|PARTIAL|UNKNOWN, got {obj.get('status')!r}"
            ) from exc
        return cls(
            status=status,
            proof=str(obj.get("proof", "none")),
            free_segment=obj.get("free_segment"),
            blocked_segment=obj.get("blocked_segment"),
            tests=int(obj.get("tests", 0)),
        )


UNKNOWN_NONE = "none"
