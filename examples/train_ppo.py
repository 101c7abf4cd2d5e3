"""Train a PPO policy (Stable-Baselines3) on an example scene with the automaton reward.

Needs the optional extra: ``pip install -e '.[rl]'`` (Stable-Baselines3 and PyTorch; install a
CPU build of torch first if you do not want pip to choose one). Then, from the repository root::

    python examples/train_ppo.py --timesteps 100000 --out recordings/ppo

prints the learning curve (mean episode reward and success rate per block of episodes) and a
deterministic evaluation, and writes ``curve.json`` and the policy under ``--out``.
examples/README.md lists what one such run reached.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCENE = HERE / "scenes" / "hide_and_see_3d.toml"

# The env options of the example: 10 s episodes at the default 48 Hz control (the attitude
# controller runs at the control rate: much slower and random commands flip the drone), the
# automaton reward with a collision penalty, the automaton and region observation, [-1, 1]
# velocity actions.
ENV_OPTIONS = dict(
    action_type="velocity",
    max_steps=480,
    reward="automaton",
    collision_penalty=1.0,
    observe_automaton=True,
    observe_regions=True,
    normalize_actions=True,
)


def make_env(scene: Path):
    """The Gymnasium env of the example (the id is registered when gymnasium is imported)."""
    import gymnasium

    return gymnasium.make(
        "parkrangers/Drones-v0",
        scene=str(scene),
        max_episode_steps=ENV_OPTIONS["max_steps"],
        **ENV_OPTIONS,
    )


def _blocks(episodes: list[dict], size: int) -> list[dict]:
    out = []
    for i in range(0, len(episodes) - size + 1, size):
        chunk = episodes[i : i + size]
        out.append(
            {
                "timesteps": chunk[-1]["t"],
                "mean_reward": sum(e["r"] for e in chunk) / size,
                "success_rate": sum(e["ok"] for e in chunk) / size,
            }
        )
    return out


def _print_point(point: dict) -> None:
    print(
        f"timesteps {point['timesteps']:>7}  mean episode reward {point['mean_reward']:+.3f}"
        f"  success {point['success_rate']:.0%}",
        flush=True,
    )


def evaluate(model, scene: Path, episodes: int, *, seed: int) -> dict:
    """Mean reward and success rate of the deterministic policy over ``episodes`` episodes."""
    env = make_env(scene)
    total, ok = 0.0, 0
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, r, term, trunc, info = env.step(action)
            total += float(r)
            done = term or trunc
        ok += info["verdict"] == "SATISFIED"
    env.close()
    return {"episodes": episodes, "mean_reward": total / episodes, "success_rate": ok / episodes}


def main() -> None:
    """Train, print the curve, evaluate, save."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", type=Path, default=SCENE, help="scene file (default: %(default)s)")
    ap.add_argument("--timesteps", type=int, default=100_000, help="default: %(default)s")
    ap.add_argument("--seed", type=int, default=0, help="default: %(default)s")
    ap.add_argument("--block", type=int, default=50, help="episodes per curve point (default: %(default)s)")
    ap.add_argument("--out", type=Path, default=Path("recordings/ppo"), help="default: %(default)s")
    args = ap.parse_args()

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    episodes: list[dict] = []

    class Episodes(BaseCallback):
        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    episodes.append(
                        {
                            "t": self.num_timesteps,
                            "r": float(info["episode"]["r"]),
                            "ok": info["verdict"] == "SATISFIED",
                        }
                    )
                    if len(episodes) % args.block == 0:
                        _print_point(_blocks(episodes[-args.block :], args.block)[0])
            return True

    env = Monitor(make_env(args.scene))
    # gSDE: exploration noise that is a smooth function of the state, so a drone drifts over
    # metres instead of jittering in place under per-tick white noise at 48 Hz; its initial
    # scale e^-2 keeps the first drifts from slamming every drone into the ground
    model = PPO(
        "MlpPolicy",
        env,
        seed=args.seed,
        n_steps=2048,
        batch_size=256,
        use_sde=True,
        policy_kwargs={"log_std_init": -2.0},
        verbose=0,
    )
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps, callback=Episodes())
    wall = time.perf_counter() - t0
    curve = _blocks(episodes, args.block)
    final = evaluate(model, args.scene, 20, seed=10_000)
    print(
        f"trained {args.timesteps} timesteps ({len(episodes)} episodes) in {wall / 60:.1f} min;"
        f" deterministic policy over {final['episodes']} episodes: mean reward"
        f" {final['mean_reward']:+.3f}, success {final['success_rate']:.0%}"
    )
    args.out.mkdir(parents=True, exist_ok=True)
    model.save(args.out / "ppo_policy")
    (args.out / "curve.json").write_text(
        json.dumps({"options": ENV_OPTIONS, "curve": curve, "final": final, "wall_s": wall}, indent=1)
    )


if __name__ == "__main__":
    main()
