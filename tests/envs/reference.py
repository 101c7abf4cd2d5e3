"""Seeded reference rollouts of the environment (imported by tests; not a test module).

``tests/data/env_reference.npz`` holds the trajectories these produced on the code before
the throughput work (issue 17): observations, rewards, verdicts, atom values and collisions
of every step. The two PyBullet cases were re-recorded once, when the four rotor forces
became their resultant and the attitude loop one compiled loop (the same arithmetic to
rounding: ``test_kernels.py``, ``test_physics.py``; verdicts, rewards, atoms and collisions
were unchanged, and the wild case's observations within float32 rounding, while the wall
case's waypoint flight grows a rounding difference ~3x per control step until the attitude
torques saturate). ``python -m tests.envs.reference [CASE ...]`` rewrites it (only do that
on purpose).
"""

from __future__ import annotations

import dataclasses

import numpy as np

import envs
from planner.scene import Robot, load_scene
from tests.envs.scenes import wall_scene
from tests.paths import REPO

DATA = REPO / "tests" / "data" / "env_reference.npz"
WILD_STARTS = ((50.0, 2.0, 14.0), (50.0, 4.0, 14.0), (50.0, 6.0, 14.0))


def wildlife_team():
    """The wildlife count with 4 drones, each with its own ``visible`` atoms to R and G."""
    scene = load_scene(REPO / "scenes" / "wildlife_count.toml")
    extra = tuple(Robot(name=f"d{i}", start=s, radius=0.2) for i, s in enumerate(WILD_STARTS))
    robots = scene.robots + extra
    formula = " & ".join(f"G !visible({r.name},R) & F visible({r.name},G)" for r in robots)
    return dataclasses.replace(
        scene, robots=robots, spec=dataclasses.replace(scene.spec, formula=formula)
    )


CASES = {
    "wild": (
        wildlife_team,
        {"wind": 0.3, "start_noise": 0.05, "reward": "automaton", "observe_regions": True},
        "velocity",
        60,
    ),
    "wall": (
        lambda: wall_scene(robots=(("x", (6.0, 3.0, 3.0)), ("y", (6.5, 10.0, 3.0)))),
        {"collision_penalty": 0.5, "observe_automaton": True},
        "waypoint",
        90,
    ),
}
# the same two in the point-mass dynamics (recorded on the code before its array rewrite)
CASES["wild_kinematic"] = (CASES["wild"][0], {**CASES["wild"][1], "dynamics": "kinematic"},
                           *CASES["wild"][2:])
CASES["wall_kinematic"] = (CASES["wall"][0], {**CASES["wall"][1], "dynamics": "kinematic"},
                           *CASES["wall"][2:])


def rollout(case: str, **options) -> dict[str, np.ndarray]:
    """One seeded rollout of ``case``: per step and agent, observation, reward and flags."""
    make, opts, kind, steps = CASES[case]
    env = envs.parallel_env(make(), action_type=kind, max_steps=steps, **opts, **options)
    obs, infos = env.reset(seed=7)
    rng = np.random.default_rng(3)
    rows: dict[str, list] = {"obs": [], "reward": [], "done": [], "verdict": [], "atoms": []}
    target = {"x": np.array([12.0, 3.0, 3.0]), "y": np.array([6.5, 10.0, 8.0])}
    for _ in range(steps):
        if not env.agents:
            break
        if kind == "velocity":
            acts = {a: rng.normal(0.0, 0.8, 3).astype(np.float32) for a in env.agents}
        else:
            acts = {a: target[a].astype(np.float32) for a in env.agents}
        obs, rew, term, trunc, infos = env.step(acts)
        for a in env.possible_agents:
            live = a in obs
            n = env.observation_space(a).shape[0]
            rows["obs"].append(obs[a] if live else np.full(n, np.nan, np.float32))
            rows["reward"].append(rew.get(a, np.nan))
            rows["done"].append(
                [term.get(a, False), trunc.get(a, False), bool(live and infos[a]["collision"])]
            )
        info = next(iter(infos.values()))
        rows["verdict"].append(info["verdict"])
        rows["atoms"].append([-1 if v is None else int(v) for v in info["atoms"].values()])
    env.close()
    return {
        "obs": np.concatenate(rows["obs"]),
        "reward": np.array(rows["reward"], dtype=np.float64),
        "done": np.array(rows["done"], dtype=bool),
        "verdict": np.array(rows["verdict"]),
        "atoms": np.array(rows["atoms"], dtype=np.int8),
    }


if __name__ == "__main__":
    import sys

    old = dict(np.load(DATA)) if DATA.is_file() else {}
    keep = sys.argv[1:] or list(CASES)  # the cases to (re)record; the others are kept
    got = {**old, **{f"{c}_{k}": v for c in keep for k, v in rollout(c).items()}}
    np.savez_compressed(DATA, **got)
    print(DATA, {k: v.shape for k, v in got.items()})
