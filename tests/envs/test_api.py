"""PettingZoo conformance (parallel, AEC, seeding) and multi-step determinism, on the shipped
scenes and on a small walled scene."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test

import envs
from tests.envs.scenes import REAL_SCENES, real_scene, wall_scene

# PettingZoo's advisory warnings that follow from the design: agents are named as in the scene
# ("x", not "player_0"), and an agent's observation holds the atoms that name it.
BENIGN = (
    "We recommend agents to be named",
    "Observations are different shapes",
    "Agents have different observation space sizes",
)

SCENE_IDS = ["wall", *REAL_SCENES]


def _scene(name: str):
    return wall_scene() if name == "wall" else real_scene(name)


def _no_other_warnings(record) -> None:
    other = [str(w.message) for w in record if not str(w.message).startswith(BENIGN)]
    assert other == []


@pytest.mark.parametrize("name", SCENE_IDS)
def test_parallel_api(name):
    env = envs.parallel_env(_scene(name), max_steps=120)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        parallel_api_test(env, num_cycles=150)
    _no_other_warnings(record)
    env.close()


@pytest.mark.parametrize("name", SCENE_IDS)
def test_aec_api(name):
    env = envs.env(scene=_scene(name), max_steps=60)
    with warnings.catch_warnings(record=True) as record:
        warnings.simplefilter("always")
        api_test(env, num_cycles=60)
    _no_other_warnings(record)


@pytest.mark.parametrize("name", SCENE_IDS)
def test_parallel_seed(name):
    scene = _scene(name)
    parallel_seed_test(lambda: envs.parallel_env(scene, wind=0.3, start_noise=0.05, max_steps=100))


def _rollout(env, seed: int, steps: int) -> list[np.ndarray]:
    rng = np.random.default_rng(1234)  # the same action sequence for every rollout
    obs, _ = env.reset(seed=seed)
    out = [np.concatenate([obs[a] for a in env.possible_agents])]
    for _ in range(steps):
        acts = {a: (0.4 * rng.standard_normal(3)).astype(np.float32) for a in env.agents}
        obs, _, _, _, infos = env.step(acts)
        out.append(np.concatenate([obs[a] for a in sorted(obs)]))
        out.append(np.array([float(i["tick"]) for i in infos.values()]))
    return out


@pytest.mark.parametrize("name", SCENE_IDS)
def test_200_steps_are_deterministic(name):
    scene = _scene(name)
    opts = dict(wind=0.5, start_noise=0.1, monitor_rays=32)
    a = envs.parallel_env(scene, **opts)
    b = envs.parallel_env(scene, **opts)
    first = _rollout(a, 7, 200)
    assert len(first) == 401
    for x, y in zip(first, _rollout(b, 7, 200)):
        np.testing.assert_array_equal(x, y)
    for x, y in zip(first, _rollout(a, 7, 200)):  # a second episode of the same env
        np.testing.assert_array_equal(x, y)
    other = _rollout(b, 8, 200)  # another seed: other start jitter and gusts
    assert not all(np.array_equal(x, y) for x, y in zip(first, other))
    a.close()
    b.close()


def test_spaces_are_cached_bounded_float32():
    env = envs.parallel_env(wall_scene(), action_type="waypoint")
    obs, _ = env.reset(seed=0)
    for agent in env.possible_agents:
        assert env.observation_space(agent) is env.observation_space(agent)
        assert env.action_space(agent) is env.action_space(agent)
        space = env.observation_space(agent)
        assert space.dtype == np.float32 and space.contains(obs[agent])
        assert env.action_space(agent).dtype == np.float32
    assert env.metadata["name"] == "parkrangers_v0" and env.metadata["is_parallelizable"]
    # x names visible(x,R), visible(x,G), visible(x,y); y names visible(x,y)
    assert env.observation_space("x").shape == (13 + 3 + 3,)
    assert env.observation_space("y").shape == (13 + 1 + 3,)
    assert list(obs["x"][13:16]) == [1.0, 0.0, 0.0]  # G seen, R hidden, y hidden (sorted)
    np.testing.assert_array_equal(env.action_space("x").high, [20, 20, 10])
    env.close()
