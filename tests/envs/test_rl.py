"""RL use of the envs: the finite-trace value at the step limit, the automaton reward, the
observation and action options, and the Gymnasium id from a fresh interpreter."""

from __future__ import annotations

import math
import subprocess
import sys

import gymnasium
import numpy as np
import pytest

import envs
from execution.tracking import Tracker
from execution.trajectory import build_trajectory
from planner.ltl import evaluate, parse
from planner.scene import load_scene
from planner.solve import solve_scene
from tests.envs.scenes import wall_scene
from tests.paths import HANG_S, REPO
from tests.planner.golden import NO_DEADLINE_S

G01 = REPO / "tests" / "golden" / "g01_hide_and_see_2d.toml"  # G !visible(x,R) & F visible(x,G)


def _plan_and_tracker(scene, env):
    plan = solve_scene(scene, time_limit_s=NO_DEADLINE_S).to_json()
    assert plan["status"] == "found"
    par = env.unwrapped.par
    traj = build_trajectory(plan, par.positions())
    spaces = {a: par.action_space(a) for a in par.possible_agents}
    return traj, Tracker(traj, action_type="waypoint", spaces=spaces)


def _fly(env, tracker, steps):
    par, dt = env.unwrapped.par, env.unwrapped.par.config.control_dt
    rewards, trace, end = [], [], None
    trace.append(dict(par.atom_values))
    for i in range(steps):
        # the 3D position: the waypoint keeps the drone's own z (2D scenes fly at z = 0.5)
        pos = {a: par.drone_state(a).pos for a in par.possible_agents}
        act = np.stack([tracker.action(a, i * dt, pos[a], dt=dt) for a in par.possible_agents])
        _, r, term, trunc, info = env.step(act)
        rewards.append(r)
        trace.append(dict(info["atoms"]))
        if term or trunc:
            end = (term, trunc, info)
            break
    return rewards, trace, end


def test_flying_the_planned_route_pays_one_at_the_step_limit():
    scene = load_scene(G01)
    probe = gymnasium.make(envs.GYM_ID, scene=scene, action_type="waypoint")
    probe.reset(seed=0)
    traj, _ = _plan_and_tracker(scene, probe)
    probe.close()
    steps = math.ceil(traj.duration * 48) + 48  # the route, then 1 s hovering at its end
    env = gymnasium.make(envs.GYM_ID, scene=scene, action_type="waypoint", max_steps=steps)
    env.reset(seed=0)
    _, tracker = _plan_and_tracker(scene, env)
    rewards, trace, (term, trunc, info) = _fly(env, tracker, steps + 10)
    assert trunc and not term and len(rewards) == steps
    # independent truth: the LTLf semantics on the recorded atom trace
    assert evaluate(parse(scene.spec.formula), trace) is True
    assert info["verdict"] == "SATISFIED" and sum(rewards) == 1.0
    assert rewards[-1] == 1.0 and set(rewards[:-1]) == {0.0}  # paid when the trace ends
    env.close()


def test_a_trace_that_ends_unsatisfied_pays_zero_and_reads_violated():
    env = gymnasium.make(envs.GYM_ID, scene=load_scene(G01), max_steps=30)
    env.reset(seed=0)  # hover at the start, G is behind the wall: F visible(x,G) never holds
    total, trace = 0.0, []
    for _ in range(40):
        _, r, term, trunc, info = env.step(np.zeros((1, 3), dtype=np.float32))
        total += r
        trace.append(info["atoms"])
        if term or trunc:
            break
    assert trunc and info["verdict"] == "VIOLATED" and total == 0.0
    assert evaluate(parse("G !visible(x, R) & F visible(x, G)"), trace) is False
    env.close()


def test_automaton_shaping_sums_to_minus_the_first_potential():
    # gamma = 1: the shaping telescopes to -Phi_0; G is unseen at the start, one tick seeing
    # it would satisfy the formula so far: distance 1, Phi_0 = -1/2
    env = envs.parallel_env(
        load_scene(G01), reward="automaton", shaping_gamma=1.0, max_steps=200,
        collision_penalty=0.25,
    )
    env.reset(seed=0)
    total = 0.0
    while env.agents:
        total += env.step({"x": np.zeros(3, dtype=np.float32)})[1]["x"]
    assert total == pytest.approx(0.5)
    # a dive into the ground: the collision penalty, then the episode's shaping
    env.reset(seed=0)
    total = 0.0
    while env.agents:
        _, rew, _, _, infos = env.step({"x": np.array([0.0, 0.0, -2.0], dtype=np.float32)})
        total += rew["x"]
    assert infos["x"]["collision"] == "bounds" and total == pytest.approx(0.5 - 0.25)
    env.close()


def test_automaton_shaping_rewards_the_tick_that_sees_the_target():
    scene = load_scene(G01)
    gamma = 0.9
    env = gymnasium.make(
        envs.GYM_ID, scene=scene, action_type="waypoint", reward="automaton",
        shaping_gamma=gamma, max_steps=700,
    )
    env.reset(seed=0)
    _, tracker = _plan_and_tracker(scene, env)
    rewards, trace, _ = _fly(env, tracker, 700)
    first = next(i for i, t in enumerate(trace) if t["visible(x,G)"] is True)
    # Phi goes from -1/2 to 0 at the step producing tick `first` (its reward is rewards[first-1])
    assert rewards[first - 1] == pytest.approx(gamma * 0.0 + 0.5)
    assert all(r == pytest.approx(-gamma * 0.5 + 0.5) for r in rewards[: first - 1])
    # accepting from then on; the last step pays +1 (satisfied) and no shaping (Phi 0 -> 0)
    assert set(rewards[first:-1]) == {0.0} and rewards[-1] == 1.0
    env.close()


def test_automaton_observation_and_region_offsets():
    scene = wall_scene()
    env = envs.parallel_env(scene, observe_automaton=True, observe_regions=True)
    obs, _ = env.reset(seed=0)
    n = len(env.automaton_states)
    k = len(env.atom_monitor.mentions("x"))
    assert env.target_regions == ("G", "R") and n >= 3
    x = obs["x"]
    assert x.shape == (13 + k + 3 + n + 1 + 6,)
    onehot = x[13 + k + 3 : 13 + k + 3 + n]
    assert sorted(onehot.tolist()) == [0.0] * (n - 1) + [1.0]
    assert x[13 + k + 3 + n] == 1.0  # x sees G, hidden from R and y: satisfied so far
    # G centre (4, 16, 1) and R centre (16, 4, 1) minus the start (3, 3, 3)
    np.testing.assert_allclose(x[-6:], [1, 13, -2, 13, 1, -2], atol=1e-5)
    env.close()


def test_normalised_actions_map_onto_the_physical_ranges():
    env = envs.parallel_env(wall_scene(), action_type="waypoint", normalize_actions=True)
    env.reset(seed=0)
    space = env.action_space("x")
    assert space.shape == (3,) and space.low.tolist() == [-1] * 3 and space.high.tolist() == [1] * 3
    # a = (-1, 0, 1) names the waypoint (0, 10, 10): the bounds' low x, middle y, top z
    np.testing.assert_allclose(env._commands(["x"], {"x": np.array([-1.0, 0.0, 1.0])})["x"], [0, 10, 10])
    rpm = envs.parallel_env(wall_scene(), action_type="rpm", normalize_actions=True)
    from envs.quadrotor import HOVER_RPM

    np.testing.assert_allclose(rpm._commands(["x"], {"x": np.zeros(4)})["x"], np.full(4, HOVER_RPM))
    np.testing.assert_allclose(rpm._commands(["x"], {"x": np.ones(4)})["x"], np.full(4, 1.05 * HOVER_RPM))
    vel = envs.parallel_env(wall_scene(), normalize_actions=True, vmax=1.5)
    np.testing.assert_allclose(vel._commands(["x"], {"x": np.array([1.0, -0.5, 0.0])})["x"], [1.5, -0.75, 0])
    for e in (env, rpm, vel):
        e.close()


def test_registration_has_max_episode_steps():
    spec = gymnasium.spec(envs.GYM_ID)
    assert spec.max_episode_steps == 2400 == envs.EnvConfig().max_steps


@pytest.mark.parametrize(
    "bad", [{"reward": "dense"}, {"shaping_gamma": 0.0}, {"collision_penalty": -1.0}]
)
def test_bad_reward_options_name_the_field(bad):
    from planner.core.errors import InputError

    with pytest.raises(InputError, match=next(iter(bad))):
        envs.parallel_env(wall_scene(), **bad)


def test_make_from_a_fresh_interpreter_in_another_directory(tmp_path):
    code = (
        "import gymnasium, sys\n"
        "assert 'envs' not in sys.modules\n"
        "env = gymnasium.make('envs:parkrangers/Drones-v0', max_steps=5)\n"
        "obs, info = env.reset(seed=0)\n"
        "print(env.unwrapped.par.scene.name, obs.shape, env.spec.max_episode_steps)\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=HANG_S
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("wildlife-count (18,) 2400")


def test_every_reached_automaton_state_is_in_the_enumeration():
    formula = "G !visible(x,R) & F (visible(x,G) & X F in(x,G))"
    env = envs.parallel_env(wall_scene(formula), observe_automaton=True)
    n = len(env.automaton_states)
    k = len(env.atom_monitor.mentions("x"))
    obs, _ = env.reset(seed=0)
    seen = []

    def state(o) -> int:
        onehot = o["x"][13 + k + 3 : 13 + k + 3 + n]
        assert onehot.sum() == 1.0  # the monitor's state is one of the enumerated ones
        return int(np.argmax(onehot))

    hold = {"x": np.zeros(3), "y": np.zeros(3)}
    seen.append(state(obs))  # x sees G at the start: waiting for in(x,G)
    env.set_position("x", (4.0, 16.0, 1.0))  # into G (west of the wall): accepting
    seen.append(state(env.step(hold)[0]))
    env.set_position("x", (16.0, 12.0, 5.0))  # east of the wall, in R's view: rejecting sink
    obs = env.step(hold)[0]
    seen.append(state(obs))
    assert len(set(seen)) == 3 and n >= 3
    assert obs["x"][13 + k + 3 + n] == 0.0 and env.monitor.verdict.value == "VIOLATED"
    env.close()
