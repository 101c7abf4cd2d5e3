"""The kinematic step's fast paths against their general forms on long seeded random
rollouts: the fused point-mass kernel (against the separate kernels with the einsum norms
and the full path check at every step), the observer's one-kernel gather (against the
concatenated source vector) and the monitor's whole-team in-box values (against the per-atom
evaluation). Observations, rewards, flags and infos must be equal, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import envs
import envs.kinematic
import envs.team_obs
from envs.kernels import gather_clip
from envs.monitoring import AtomMonitor
from execution.bench_env import team_scene
from planner.scene import load_scene
from tests.envs.scenes import wall_scene
from tests.paths import REPO


def _general_paths(monkeypatch) -> None:
    fused = envs.kinematic.kinematic_step

    def separate(*args):  # a squared-norm bound of -inf: every step takes the einsum norms
        k = args[8].copy()
        k[7] = -np.inf
        return fused(*args[:8], k, *args[9:])

    def concatenated(pos, vel, quat, ang, flags, idx, low, high, out):
        gather_clip(np.concatenate([pos, vel, quat, ang, flags], axis=None), idx, low, high, out)

    def per_atom(self, team):
        return self._evaluate(team[self._robot_rows], dict(zip(self._robot_names, team)))

    monkeypatch.setattr(envs.kinematic, "kinematic_step", separate)
    monkeypatch.setattr(envs.team_obs, "team_gather_clip", concatenated)
    monkeypatch.setattr(AtomMonitor, "evaluate_team", per_atom)


def _wild():
    return team_scene(load_scene(REPO / "scenes" / "wildlife_count.toml"), 4)


def _crowd():  # four drones close together: drone-drone contacts and the wall
    robots = (("x", (3.0, 3.0, 3.0)), ("y", (3.0, 6.0, 3.0)), ("z", (4.0, 4.5, 3.0)),
              ("w", (5.0, 4.5, 4.0)))
    return wall_scene(robots=robots)


CASES = {  # scene, options, steps, episodes, action std (0: fly to the team's centre)
    "wild_storm": (_wild, {"wind": 9.0, "start_noise": 0.1}, 600, 1, 0.8),
    "wild_calm": (_wild, {"reward": "automaton", "normalize_actions": True}, 600, 1, 0.5),
    "crowd": (_crowd, {"observe_automaton": True, "collision_penalty": 0.5}, 200, 4, 0.0),
    "wall_waypoint": (lambda: wall_scene(), {"action_type": "waypoint", "wind": 2.0}, 300, 2,
                      1.0),
}


def _rollout(case: str) -> list:
    make, opts, steps, episodes, std = CASES[case]
    env = envs.parallel_env(make(), dynamics="kinematic", max_steps=steps, **opts)
    rng = np.random.default_rng(11)
    lo, hi = env.engine.bounds_lo, env.engine.bounds_hi
    out = []
    for ep in range(episodes):
        out.append(env.reset(seed=ep))
        while env.agents:
            at = env.positions()
            acts: dict[str, object] = {}
            for a in env.agents:
                if rng.random() < 0.05:
                    continue  # holds
                if env.config.action_type == "waypoint":
                    acts[a] = rng.uniform(lo - 1.0, hi + 1.0).astype(np.float32)
                elif std == 0.0:
                    centre = np.mean([at[b] for b in env.agents], axis=0)
                    acts[a] = np.clip(2.0 * (centre - at[a]) + rng.normal(0, 0.3, 3), -2, 2)
                else:
                    acts[a] = rng.normal(0.0, std, 3).astype(np.float32)
            out.append(env.step(acts))
    env.close()
    return out


def _same(a, b) -> bool:
    if type(a) is not type(b):
        return False
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, float):
        return np.float64(a).tobytes() == np.float64(b).tobytes()
    return bool(a == b)


@pytest.mark.parametrize("case", sorted(CASES))
def test_fast_paths_equal_the_general_forms(case, monkeypatch):
    fast = _rollout(case)
    with monkeypatch.context() as m:
        _general_paths(m)
        general = _rollout(case)
    assert len(fast) == len(general) > 100
    for k, (f, g) in enumerate(zip(fast, general)):
        assert _same(f, g), (case, k)
    ends = [info["collision"] for step in fast[1:] if len(step) == 5 for info in step[4].values()]
    if case == "crowd":
        assert any(c and c.startswith("drone") for c in ends)
