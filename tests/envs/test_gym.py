"""The central Gymnasium env ``parkrangers/Drones-v0``: registration, checker, stacking, render."""

from __future__ import annotations

import importlib
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.gym_env import DronesGymEnv
from planner.core.errors import InputError
from tests.envs.scenes import real_scene, wall_scene


def test_registered_at_import_and_reimport_is_harmless():
    spec = gymnasium.spec(envs.GYM_ID)
    assert spec.entry_point == "envs.gym_env:DronesGymEnv"
    importlib.reload(envs)  # a second registration attempt must not warn or fail
    assert gymnasium.spec(envs.GYM_ID).entry_point == spec.entry_point


def test_check_env_on_the_registered_id_without_silencing_warnings():
    real_scene("wildlife_count.toml")
    env = gymnasium.make(envs.GYM_ID, max_steps=200)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)
    env.close()


def test_check_env_two_drones_rgb_array():
    env = gymnasium.make(envs.GYM_ID, scene=wall_scene(), render_mode="rgb_array", max_steps=50)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)  # also makes and renders the "human" mode (DIRECT headless)
    env.close()


def test_stacked_spaces_step_and_slices():
    env = DronesGymEnv(wall_scene(), max_steps=200)
    assert env.action_space.shape == (2, 3)
    n = env.observation_space.shape[0]
    assert n == env.par.observation_space("x").shape[0] + env.par.observation_space("y").shape[0]
    obs, info = env.reset(seed=5)
    assert env.observation_space.contains(obs)
    x = obs[env.obs_slices["x"]]
    np.testing.assert_allclose(x[:3], (3.0, 3.0, 3.0), atol=1e-6)
    assert info["verdict"] == "INCONCLUSIVE" and info["collisions"] == {}
    act = np.zeros((2, 3), dtype=np.float32)
    act[1] = (0.0, 0.0, -2.0)  # y dives into the ground: bounds collision ends the episode
    for _ in range(200):
        obs, reward, term, trunc, info = env.step(act)
        if term or trunc:
            break
    assert term and not trunc and info["collisions"] == {"y": "bounds"}
    assert env.observation_space.contains(obs) and reward == 0.0
    with pytest.raises(InputError, match="shape"):
        env.step(np.zeros(3))
    env.close()


def test_rgb_array_render():
    env = envs.parallel_env(wall_scene(), render_mode="rgb_array", render_size=(160, 120))
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (120, 160, 3) and img.dtype == np.uint8
    assert img.std() > 5.0  # the wall and the ground regions are drawn, not a blank frame
    env.close()
    chase = envs.parallel_env(wall_scene(), render_mode="rgb_array", camera="chase")
    chase.reset(seed=0)
    assert chase.render().shape == (240, 320, 3)
    assert envs.parallel_env(wall_scene()).render() is None  # render_mode None


def test_default_scene_and_aec_forms():
    real_scene("wildlife_count.toml")
    par = envs.parallel_env()
    assert par.possible_agents == ["x"] and par.scene.name == "wildlife-count"
    raw = envs.raw_env(scene=wall_scene())
    assert raw.unwrapped.__class__ is envs.ParkRangersParallelEnv
    raw.reset(seed=0)
    assert raw.agent_selection == "x"
    par.close()
