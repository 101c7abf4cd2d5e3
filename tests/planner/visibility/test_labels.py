"""Label and Status value objects: validation and the JSON form of LABELS.json."""

from __future__ import annotations

import json

import pytest

from planner.visibility import Label, Status


def test_json_round_trip():
    lab = Label(
        status=Status.PARTIAL,
        proof="witness",
        free_segment=((0, 1, 2), (3, 4, 5)),
        blocked_segment=((0.5, 1, 2), (3, 4.5, 5)),
        tests=7,
    )
    obj = lab.to_json()
    assert obj == {
        "status": "PARTIAL",
        "proof": "witness",
        "free_segment": [[0.0, 1.0, 2.0], [3.0, 4.0, 5.0]],
        "blocked_segment": [[0.5, 1.0, 2.0], [3.0, 4.5, 5.0]],
    }
    back = Label.from_json(json.loads(json.dumps(obj)))
    assert back.status is Status.PARTIAL and back.free_segment == lab.free_segment
    assert Label.from_json({"status": "OCCLUDED", "proof": "parity"}).to_json() == {
        "status": "OCCLUDED",
        "proof": "parity",
    }


def test_status_is_a_string_enum():
    assert Status("FULL") is Status.FULL
    assert Status.OCCLUDED == "OCCLUDED" and str(Status.UNKNOWN) == "UNKNOWN"
    assert Label(status="FULL", proof="hull").status is Status.FULL


@pytest.mark.parametrize(
    "kwargs",
    [
        {"status": Status.PARTIAL, "proof": "witness"},  # no witnesses
        {"status": Status.FULL, "proof": "hull", "free_segment": ((0, 0), (1, 1))},
        {"status": Status.FULL, "proof": ""},
        {"status": "MAYBE", "proof": "x"},
        {
            "status": Status.PARTIAL,
            "proof": "w",
            "free_segment": ((0, 0), (1, 1, 1)),
            "blocked_segment": ((0, 0), (1, 1)),
        },
        {"status": Status.UNKNOWN, "proof": "none", "tests": -1},
    ],
)
def test_invalid_labels_are_rejected(kwargs):
    with pytest.raises(ValueError):
        Label(**kwargs)


def test_labels_are_frozen_and_hashable():
    lab = Label(status=Status.FULL, proof="hull")
    with pytest.raises(AttributeError):
        lab.status = Status.OCCLUDED  # type: ignore[misc]
    assert {lab, Label(status=Status.FULL, proof="hull")} == {lab}
    assert lab.decided and not Label(status=Status.UNKNOWN, proof="none").decided


def test_label_pair_validates_its_input():
    from planner.visibility import label_pair
    from tests.planner.visibility.worlds import B, world

    w = world([B([18, 0, 0], [22, 40, 10])])
    a, b = B([2, 2, 2], [6, 6, 6]), B([30, 30, 2], [34, 34, 6])
    with pytest.raises(ValueError):
        label_pair(w, a, b, method="exact")
    with pytest.raises(ValueError):
        label_pair(w, B([2, 2], [6, 6]), b)
    with pytest.raises(TypeError):
        label_pair(w, (a.lo, a.hi), b)
    # points are boxes too: a point pair is a single segment
    lab = label_pair(w, B([2, 2, 2], [2, 2, 2]), B([34, 34, 2], [34, 34, 2]))
    assert lab.status is Status.OCCLUDED
    assert (
        label_pair(w, B([2, 2, 12], [2, 2, 12]), B([34, 34, 12], [34, 34, 12])).status
        is Status.FULL
    )
