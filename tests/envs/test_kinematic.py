"""The point-mass dynamics (``dynamics="kinematic"``): its response, its collisions, the
PettingZoo checker, and plans flown in both dynamics reaching the same verdict."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test

import envs
from envs.kinematic import A_MAX
from execution.faults import parse_push
from execution.rollout import rollout
from planner.core.errors import InputError
from planner.scene import load_scene
from tests.envs.scenes import wall_scene
from tests.paths import EXECUTION_DATA


def _env(**kw):
    return envs.parallel_env(wall_scene(), dynamics="kinematic", **kw)


def test_rpm_actions_and_unknown_dynamics_are_rejected():
    with pytest.raises(InputError, match="dynamics"):
        _env(action_type="rpm")
    with pytest.raises(InputError, match="dynamics"):
        envs.parallel_env(wall_scene(), dynamics="rigid")


def test_velocity_command_is_tracked_with_bounded_acceleration():
    env = _env(max_steps=400)
    env.reset(seed=0)
    start = env.drone_state("x").pos.copy()
    speeds, last = [], env.drone_state("x").vel.copy()
    for _ in range(144):  # 3 s at 48 Hz
        env.step({"x": np.array([1.0, 0.0, 0.0], np.float32)})
        st = env.drone_state("x")
        assert np.linalg.norm(st.vel - last) * 48 <= A_MAX + 1e-9
        last = st.vel.copy()
        speeds.append(st.vel[0])
    st = env.drone_state("x")
    assert abs(st.vel[0] - 1.0) < 0.01  # settled on the command
    assert max(speeds) < 1.1  # no large overshoot
    assert st.pos[1:] == pytest.approx(start[1:], abs=1e-12)  # only x moves
    # the reference runs 1 m/s after its 0.25 s ramp; the drone lags it by a bounded amount
    assert 3.0 - 0.125 - 0.6 < st.pos[0] - start[0] < 3.0
    np.testing.assert_array_equal(st.quat, [0.0, 0.0, 0.0, 1.0])
    # y held still: exactly at rest where it started
    np.testing.assert_array_equal(env.drone_state("y").pos, [13.0, 10.0, 3.0])
    env.close()


def test_wall_and_drone_collisions():
    env = _env(max_steps=400)
    env.reset(seed=0)
    for _ in range(200):  # x flies east into the wall at x = 8
        _, _, term, _, infos = env.step({"x": np.array([2.0, 0.0, 0.0], np.float32)})
        if term.get("x"):
            break
    assert infos["x"]["collision"] == "obstacle 0" and 7.0 < infos["x"]["position"][0] < 8.5
    env.close()
    env = envs.parallel_env(
        wall_scene(robots=(("x", (3.0, 3.0, 3.0)), ("y", (3.0, 6.0, 3.0)))),
        dynamics="kinematic",
    )
    env.reset(seed=0)
    for _ in range(200):
        acts = {"x": np.array([0, 1.0, 0], np.float32), "y": np.array([0, -1.0, 0], np.float32)}
        _, _, term, _, infos = env.step(acts)
        if any(term.values()):
            break
    assert infos["x"]["collision"] == "drone y" and infos["y"]["collision"] == "drone x"
    gap = np.linalg.norm(np.subtract(infos["x"]["position"], infos["y"]["position"]))
    assert 0.06 < gap <= 0.12
    env.close()


def test_parallel_api():
    env = _env(max_steps=120)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        parallel_api_test(env, num_cycles=150)
    env.close()


@pytest.mark.parametrize(
    ("name", "pushes"), [("wall_one", ()), ("wall_two", ()), ("wall_one", ("200:0,0,7@x",))]
)
def test_plan_flown_in_both_dynamics_agrees_on_the_verdict(name, pushes):
    scene = load_scene(EXECUTION_DATA / f"{name}.toml")
    plan = json.loads((EXECUTION_DATA / f"{name}.plan.json").read_text())
    faults = [parse_push(p, dims=3, robots=["x"]) for p in pushes]
    reps = [
        rollout(scene, plan, seed=3, pushes=faults, dynamics=d).report
        for d in ("pybullet", "kinematic")
    ]
    assert reps[0]["verdict"] == reps[1]["verdict"]
    assert reps[0]["stop_reason"] == reps[1]["stop_reason"]
