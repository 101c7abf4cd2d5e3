"""``envs.vector_env``: N = 2 copies in parallel processes step exactly like two lone envs
reset with the same seeds."""

from __future__ import annotations

import numpy as np
import pytest

import envs
from envs.gym_env import DronesGymEnv
from planner.core.errors import InputError
from tests.envs.scenes import wall_scene

OPTIONS = {"wind": 0.5, "start_noise": 0.1, "max_steps": 30}


def test_async_vector_env_equals_sequential_stepping():
    scene = wall_scene()
    vec = envs.vector_env(2, scene, **OPTIONS)
    lone = [DronesGymEnv(scene, **OPTIONS) for _ in range(2)]
    try:
        obs, _ = vec.reset(seed=11)
        want = [e.reset(seed=11 + i)[0] for i, e in enumerate(lone)]
        np.testing.assert_array_equal(obs, np.stack(want))
        assert not np.array_equal(want[0], want[1])  # the seeds differ: so do the starts
        rng = np.random.default_rng(0)
        for _ in range(25):
            act = rng.uniform(-1.0, 1.0, (2, *lone[0].action_space.shape)).astype(np.float32)
            obs, rew, term, trunc, _ = vec.step(act)
            for i, e in enumerate(lone):
                o, r, te, tr, _ = e.step(act[i])
                np.testing.assert_array_equal(obs[i], o)
                assert (rew[i], term[i], trunc[i]) == (r, te, tr)
    finally:
        vec.close()
        for e in lone:
            e.close()


def test_bad_count_is_rejected():
    with pytest.raises(InputError, match="at least 1"):
        envs.vector_env(0, wall_scene())
