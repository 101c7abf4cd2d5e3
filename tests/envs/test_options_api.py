"""PettingZoo's and Gymnasium's checkers on every new option (reward, observation, actions),
with an episode short enough that the checkers also cross the step limit (trace closed)."""

from __future__ import annotations

import warnings

import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test

import envs
from tests.envs.scenes import wall_scene

BENIGN = (
    "We recommend agents to be named",
    "Observations are different shapes",
    "Agents have different observation space sizes",
)

COMBOS = {
    "all-on-velocity": dict(
        reward="automaton", observe_automaton=True, observe_regions=True, normalize_actions=True
    ),
    "waypoint-normalised-regions": dict(
        action_type="waypoint", normalize_actions=True, observe_regions=True
    ),
    "rpm-normalised-automaton": dict(
        action_type="rpm", normalize_actions=True, observe_automaton=True, collision_penalty=1.0
    ),
    "automaton-reward-discounted": dict(reward="automaton", shaping_gamma=0.9),
}


def _clean(record) -> None:
    assert [str(w.message) for w in record if not str(w.message).startswith(BENIGN)] == []


@pytest.mark.parametrize("name", COMBOS)
def test_pettingzoo_checkers(name):
    opts = COMBOS[name]
    par = envs.parallel_env(wall_scene(), max_steps=40, **opts)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        parallel_api_test(par, num_cycles=60)
        api_test(envs.env(scene=wall_scene(), max_steps=30, **opts), num_cycles=40)
    _clean(record)
    par.close()


@pytest.mark.parametrize("name", COMBOS)
def test_gymnasium_checker(name):
    env = gymnasium.make(envs.GYM_ID, scene=wall_scene(), max_steps=40, **COMBOS[name])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    obs, _ = env.reset(seed=0)
    for _ in range(45):  # across the step limit: the spaces still hold
        obs, reward, term, trunc, _ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs) and isinstance(reward, float)
        if term or trunc:
            break
    env.close()
