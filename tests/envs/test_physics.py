"""Flight physics and control: hover, velocity and waypoint tracking, free fall, collisions,
actions validation, fault-injection hooks."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

import envs
from envs.quadrotor import HOVER_RPM, MAX_RPM
from envs.spaces import checked_action, checked_actions
from planner.core.errors import InputError
from tests.envs.scenes import REPO, real_scene, wall_scene

ZERO = np.zeros(3, dtype=np.float32)


def _solo(start=(3.0, 3.0, 3.0), formula="F visible(x,G)", **options):
    scene = wall_scene(formula, robots=(("x", start),))
    return envs.parallel_env(scene, **options)


def test_hover_holds_position_within_5cm_for_10s():
    env = _solo()
    env.reset(seed=0)
    start = env.positions()["x"].copy()
    worst = 0.0
    for _ in range(10 * env.config.control_hz):
        env.step({"x": ZERO})
        worst = max(worst, float(np.linalg.norm(env.positions()["x"] - start)))
    assert env.sim_time == pytest.approx(10.0)
    assert worst < 0.05


@pytest.mark.parametrize(("wind", "bound"), [(0.1, 0.05), (0.5, 0.2)])
def test_hover_in_gusts_stays_close(wind, bound):
    env = _solo(wind=wind)
    env.reset(seed=3)
    start = env.positions()["x"].copy()
    dev = []
    for _ in range(10 * env.config.control_hz):
        env.step({"x": ZERO})
        dev.append(float(np.linalg.norm(env.positions()["x"] - start)))
    assert 0.005 < max(dev) < bound  # the gusts push the drone, the controller holds it


def test_velocity_step_is_tracked():
    env = _solo(start=(1.0, 10.0, 4.0), formula="F in(x,G)")
    env.reset(seed=0)
    cmd = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    speeds = []
    for k in range(3 * env.config.control_hz):
        obs, *_ = env.step({"x": cmd})
        if k >= 2 * env.config.control_hz:
            speeds.append(obs["x"][3:6].astype(np.float64))
    v = np.array(speeds)
    assert np.all(np.abs(v[:, 0] - 1.0) < 0.1)
    assert np.all(np.abs(v[:, 1:]) < 0.1)


def test_waypoint_is_reached():
    env = _solo(action_type="waypoint", vmax=1.5)
    env.reset(seed=0)
    target = np.array([5.0, 6.0, 5.0], dtype=np.float32)
    for _ in range(8 * env.config.control_hz):
        env.step({"x": target})
    assert np.linalg.norm(env.positions()["x"] - target) < 0.1
    assert np.linalg.norm(env.drone_state("x").vel) < 0.1


def test_thrust_resultant_flies_like_four_rotor_forces():
    """The body flown by the env's two calls per step (thrust resultant at its centre, yaw
    torque) and one flown by four rotor forces plus the yaw torque (PyBullet sums them),
    under the same random rotor speeds for 2 s of tumbling flight: the same to ~1e-9."""
    import functools

    import pybullet as p

    from envs.quadrotor import KF, KM, ROTOR_POSITIONS, YAW_SIGNS, Quadrotor

    c = p.connect(p.DIRECT)
    try:
        p.setTimeStep(1 / 240, physicsClientId=c)
        p.setGravity(0, 0, -9.8, physicsClientId=c)
        env_drone, ref = Quadrotor(c, [0.0, 0.0, 5.0]), Quadrotor(c, [3.0, 0.0, 5.0])
        vecs = [[0.0, 0.0, 0.0] for _ in range(5)]
        calls = [
            functools.partial(p.applyExternalForce, ref.body, -1, v, list(at), p.LINK_FRAME,
                              physicsClientId=c)
            for v, at in zip(vecs, ROTOR_POSITIONS)
        ]
        calls.append(functools.partial(p.applyExternalTorque, ref.body, -1, vecs[4],
                                       p.LINK_FRAME, physicsClientId=c))
        rng = np.random.default_rng(0)
        moved = 0.0
        for _ in range(96):
            rpm = HOVER_RPM * (1 + 0.05 * rng.standard_normal(4))
            env_drone.set_rpm(rpm)
            for v, f in zip(vecs, rpm**2 * KF):
                v[2] = float(f)
            vecs[4][2] = float(np.dot(YAW_SIGNS, rpm**2) * KM)
            for _ in range(5):
                for call in [*env_drone.force_calls(), *calls]:
                    call()
                p.stepSimulation(physicsClientId=c)
            (a, qa), (b, qb) = (p.getBasePositionAndOrientation(d.body, physicsClientId=c)
                                for d in (env_drone, ref))
            assert np.allclose(np.subtract(a, b), (-3.0, 0.0, 0.0), atol=1e-9)
            assert np.allclose(qa, qb, atol=1e-9)
            moved = max(moved, abs(qa[0]) + abs(qa[1]))
        assert moved > 0.1  # it did tumble: the torques mattered
    finally:
        p.disconnect(physicsClientId=c)


def test_free_fall_and_full_thrust_without_damping():
    env = _solo(action_type="rpm", start=(3.0, 3.0, 9.0))
    env.reset(seed=0)
    n = env.config.control_hz // 2  # 0.5 s
    for _ in range(n):
        env.step({"x": np.zeros(4, dtype=np.float32)})
    vz = env.drone_state("x").vel[2]
    assert vz == pytest.approx(-9.8 * 0.5, rel=1e-3)  # no linear damping
    env.reset(seed=0, options={"start": {"x": (3.0, 3.0, 1.0)}})
    for _ in range(n):
        env.step({"x": np.full(4, MAX_RPM, dtype=np.float32)})
    # thrust-to-weight 2.25: net upward acceleration 1.25 g
    assert env.drone_state("x").vel[2] == pytest.approx(1.25 * 9.8 * 0.5, rel=1e-2)
    env.reset(seed=0)
    for _ in range(n):
        env.step({"x": np.full(4, HOVER_RPM, dtype=np.float32)})
    assert np.linalg.norm(env.drone_state("x").vel) < 1e-6


def test_flying_into_the_wall_ends_the_agent_with_collision_info():
    env = _solo(start=(6.0, 10.0, 4.0))
    env.reset(seed=0)
    cmd = np.array([1.0, 0.0, 0.0], dtype=np.float32)
    for _ in range(10 * env.config.control_hz):
        obs, rew, term, trunc, infos = env.step({"x": cmd})
        if term.get("x"):
            break
    assert term["x"] and not trunc["x"]
    assert infos["x"]["collision"] == "obstacle 0"
    assert env.agents == []
    x = env.positions()["x"][0]
    assert 7.85 < x < 8.0  # the 6 cm rotor disc touches the wall face x = 8
    assert env.step({}) == ({}, {}, {}, {}, {})


def test_drones_colliding_with_each_other():
    scene = wall_scene("F visible(x,y)", robots=(("x", (2.0, 10.0, 4.0)), ("y", (5.0, 10.0, 4.0))))
    env = envs.parallel_env(scene)
    env.reset(seed=0)
    acts = {"x": np.array([1, 0, 0], np.float32), "y": np.array([-1, 0, 0], np.float32)}
    for _ in range(4 * env.config.control_hz):
        _, _, term, _, infos = env.step(acts)
        if any(term.values()):
            break
    assert term == {"x": True, "y": True}
    assert infos["x"]["collision"] == "drone y"
    assert infos["y"]["collision"] == "drone x"


def test_leaving_the_bounds_is_a_collision():
    env = _solo(start=(3.0, 3.0, 9.5))
    env.reset(seed=0)
    for _ in range(5 * env.config.control_hz):
        _, _, term, _, infos = env.step({"x": np.array([0, 0, 2], np.float32)})
        if term["x"]:
            break
    assert infos["x"]["collision"] == "bounds"
    assert env.positions()["x"][2] > 10.0


def test_truncation_at_max_steps():
    env = _solo(max_steps=5)
    env.reset(seed=0)
    for k in range(5):
        _, _, term, trunc, _ = env.step({"x": ZERO})
        assert trunc["x"] == (k == 4) and not term["x"]
    assert env.agents == []


def test_verdict_reward_and_termination():
    # x starts west of the wall; G is west too: flying into G satisfies F in(x,G)
    env = _solo(start=(4.0, 10.0, 1.0), formula="F in(x,G)", terminate_on_verdict=True)
    obs, infos = env.reset(seed=0)
    assert infos["x"]["atoms"] == {"in(x,G)": False} and obs["x"][13] == 0.0
    total, steps = 0.0, 0
    for steps in range(1, 20 * env.config.control_hz):  # noqa: B007
        obs, rew, term, trunc, infos = env.step({"x": np.array([0, 1, 0], np.float32)})
        total += rew["x"]
        if term["x"]:
            break
    assert infos["x"]["verdict"] == "SATISFIED"
    assert infos["x"]["atoms"]["in(x,G)"] is True
    assert total == 1.0 and rew["x"] == 1.0
    assert 14.0 < env.positions()["x"][1] < 14.2  # entered G (y >= 14) at this tick
    assert list(obs["x"][-3:]) == [1.0, 0.0, 0.0]
    assert infos["x"]["tick"] == steps


@pytest.mark.parametrize(
    ("action", "match"),
    [
        (np.array([0.0, np.nan, 0.0]), "'x'.*finite"),
        (np.zeros(4), "'x'.*shape"),
        ("fast", "'x'.*numeric"),
    ],
)
def test_bad_actions_raise_input_error_naming_the_agent(action, match):
    env = _solo()
    env.reset(seed=0)
    with pytest.raises(InputError, match=match):
        env.step({"x": action})
    with pytest.raises(ValueError, match="unknown agent 'q'"):
        env.step({"q": ZERO})


def test_bad_options_raise_input_error():
    with pytest.raises(InputError, match="action_type"):
        _solo(action_type="thrust")
    with pytest.raises(InputError, match="multiple"):
        _solo(control_hz=50)


def test_push_and_set_position_move_the_drone_and_the_monitor():
    env = _solo(formula="F in(x,G)")
    env.reset(seed=0)
    env.push("x", (0.0, 0.5, 0.0))
    assert np.allclose(env.positions()["x"], (3.0, 3.5, 3.0))
    env.set_position("x", (4.0, 16.0, 1.0))  # inside G
    _, _, _, _, infos = env.step({"x": ZERO})
    assert infos["x"]["atoms"]["in(x,G)"] is True
    assert np.linalg.norm(env.positions()["x"] - (4.0, 16.0, 1.0)) < 0.01  # holds there
    assert env.monitor.verdict.value == "SATISFIED" and env.sim_time > 0
    with pytest.raises(InputError):
        env.set_position("x", (1.0, 2.0))


def test_2d_scene_flies_in_the_lifted_plane():
    env = envs.parallel_env(REPO / "tests" / "data" / "scenes" / "wall_2d.toml")
    _, infos = env.reset(seed=0)
    assert infos["x"]["position"] == [2.0, 2.0]
    assert env.atom_values == {"visible(x,G)": False, "visible(x,R)": False}  # behind the wall
    for _ in range(12 * env.config.control_hz):
        _, _, term, _, infos = env.step({"x": np.array([1.0, 0.0, 0.0], np.float32)})
        if term["x"]:
            break
    assert infos["x"]["collision"] == "obstacle 0"
    x, y = env.positions()["x"]
    assert 7.35 < x < 7.5 and abs(y - 2.0) < 0.05
    assert abs(env.drone_state("x").pos[2] - 0.5) < 0.05  # z = 0.5, the lifted 2D plane


def test_terrain_and_turbines_are_collision_bodies():
    env = envs.parallel_env(real_scene("wildlife_count.toml"))
    env.reset(seed=0, options={"start": {"x": (52.0, 10.0, 6.0)}})
    for _ in range(10 * env.config.control_hz):
        _, _, term, _, infos = env.step({"x": np.array([0, 0, -1.5], np.float32)})
        if term["x"]:
            break
    assert infos["x"]["collision"] == "obstacle 5"  # the heightmap terrain
    assert 0.5 < env.positions()["x"][2] < 3.5

    env = envs.parallel_env(real_scene("industrial_survey.toml"))
    tower = env.scene.obstacles[1]
    x0, y0, z0 = tower.position
    start = (x0 - 6.0, y0, z0 + 0.3 * tower.hub_height)
    env.reset(seed=0, options={"start": {"x": start}})
    for _ in range(10 * env.config.control_hz):
        _, _, term, _, infos = env.step(
            {"x": np.array([1.5, 0, 0], np.float32), "y": np.zeros(3, np.float32)}
        )
        if term["x"]:
            break
    assert infos["x"]["collision"] == "obstacle 1"  # the first turbine's tower
    assert env.agents == ["y"]


def test_team_actions_are_checked_like_each_agent_alone():
    space = spaces.Box(-2.0, 2.0, (3,), dtype=np.float32)
    given = {"a": [0.5, -3.0, 1e-8], "b": np.array([2.5, 0.1, -0.1], np.float32), "c": (0, 0, 1)}
    got = checked_actions(list(given), given, space)
    for agent, action in given.items():  # the batched path gives each agent's own result
        np.testing.assert_array_equal(got[agent], checked_action(agent, action, space))
        assert got[agent].dtype == np.float64
    assert got["a"].tolist() == [0.5, -2.0, 1e-8]  # clipped into the box, float64 kept
    held = checked_actions(["a", "b"], {"a": [1.0, 1.0, 1.0]}, space)
    assert held["b"] is None and held["a"].tolist() == [1.0, 1.0, 1.0]
    # one bad action among good ones: the per-agent check names it
    with pytest.raises(InputError, match="'b'.*finite"):
        checked_actions(["a", "b"], {"a": [0, 0, 0], "b": [0, np.inf, 0]}, space)
    with pytest.raises(InputError, match="'a'.*shape"):
        checked_actions(["a", "b"], {"a": [0, 0], "b": [0, 0, 0]}, space)
