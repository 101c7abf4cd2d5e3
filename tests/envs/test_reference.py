"""The environment's seeded rollouts are bit-identical to the recorded ones (made before the
throughput work of issue 17; see tests/envs/reference.py): observations, rewards,
terminations, verdicts and atom values."""

from __future__ import annotations

import numpy as np
import pytest

from tests.envs.reference import CASES, DATA, rollout


@pytest.mark.parametrize("case", sorted(CASES))
def test_rollout_matches_recorded_reference(case):
    want = np.load(DATA)
    got = rollout(case)
    for key, value in got.items():
        ref = want[f"{case}_{key}"]
        assert value.shape == ref.shape, key
        if value.dtype.kind == "f":
            assert np.array_equal(value, ref, equal_nan=True), key
        else:
            assert np.array_equal(value, ref), key
