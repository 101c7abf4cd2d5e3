"""``envs.pettingzoo_vector_env``: N = 2 copies of the PettingZoo form (SuperSuit's vector
form, one row per agent and copy) step exactly like two lone envs reset with the same seeds,
through a collision (the crashed drone stays as a zero row) and the copy's automatic reset."""

from __future__ import annotations

import numpy as np
import pytest

import envs
from envs.pz_vector import FixedAgents
from planner.core.errors import InputError
from tests.envs.scenes import wall_scene

pytest.importorskip("supersuit")

# x starts 1 m west of the wall (x in [8, 10]) and is driven east: it crashes mid-episode
SCENE = wall_scene(
    "G !visible(x,R) & G !visible(y,R)", robots=(("x", (7.0, 3.0, 3.0)), ("y", (13.0, 10.0, 3.0)))
)
OPTIONS = {"wind": 0.5, "start_noise": 0.1, "max_steps": 40, "normalize_actions": True}


def _lone_step(env: FixedAgents, act: np.ndarray):
    """One step of a lone copy as the vector form does it (reset without a seed when done)."""
    obs, rew, term, trunc, _ = env.step(dict(zip(env.possible_agents, act)))
    rows = [np.array([d[a] for a in env.possible_agents]) for d in (obs, rew, term, trunc)]
    if not env.agents:
        fresh, _ = env.reset()
        rows[0] = np.array([fresh[a] for a in env.possible_agents])
    return rows


@pytest.mark.parametrize("processes", [True, False])
def test_pettingzoo_vector_env_equals_sequential_stepping(processes):
    vec = envs.pettingzoo_vector_env(2, SCENE, processes=processes, **OPTIONS)
    lone = [FixedAgents(envs.parallel_env(SCENE, **OPTIONS)) for _ in range(2)]
    crashed = resets = 0
    try:
        obs, _ = vec.reset(seed=5)
        assert obs.shape[0] == 4  # 2 copies x 2 agents
        want = [e.reset(seed=5 + i)[0] for i, e in enumerate(lone)]
        np.testing.assert_array_equal(obs, np.stack([w[a] for w in want for a in ("x", "y")]))
        assert not np.array_equal(obs[0], obs[2])  # the seeds differ: so do the starts
        rng = np.random.default_rng(1)
        for _ in range(50):
            act = rng.uniform(-0.3, 0.3, (4, 3)).astype(np.float32)
            act[0::2, 0] = 1.0  # both copies' x fly east into the wall
            obs, rew, term, trunc, _ = vec.step(act)
            for i, e in enumerate(lone):
                o, r, te, tr = _lone_step(e, act[2 * i : 2 * i + 2])
                rows = slice(2 * i, 2 * i + 2)
                np.testing.assert_array_equal(obs[rows], o)
                np.testing.assert_array_equal(rew[rows], r.astype(np.float32))
                np.testing.assert_array_equal(term[rows].astype(bool), te)
                np.testing.assert_array_equal(trunc[rows].astype(bool), tr)
            crashed += int(term[0] and not term[1])
            resets += int(trunc[1])
        assert crashed and resets  # the crash path and the reset path were both taken
    finally:
        vec.close()
        for e in lone:
            e.close()


def test_agents_with_different_observations_are_rejected():
    with pytest.raises(InputError, match="differ in shape"):
        envs.pettingzoo_vector_env(2, wall_scene())  # x names three atoms, y one


def test_bad_count_is_rejected():
    with pytest.raises(InputError, match="at least 1"):
        envs.pettingzoo_vector_env(0, SCENE)
