"""PPO (Stable-Baselines3) on a cablesim environment with a stated budget of steps, against the
MPC expert's return on the same episodes: the learning curve a learning researcher starts from.

Needs the optional extra: ``pip install 'cablesim[rl]'`` (torch; the CPU wheel is enough). The
environments are the threaded vector environments (``cablesim.envs.sb3``), the observations and
rewards normalized by SB3's ``VecNormalize``; every other PPO setting is SB3's default. The
curve is the mean return of the episodes that ended in each rollout; the expert's return is the
mean over the evaluation seeds of ``cablesim.envs.expert``. Writes ``OUT/ppo_ENV.json``, the
table ``train_ppo_ENV.md`` and the figure ``train_ppo_ENV.png`` (docs).

    python scripts/train_ppo.py --env cable --steps 200000
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from bench_report import write_figure, write_table

import cablesim.envs

ENVS = {  # name: env id, its MPC expert, episode length (s)
    "cable": ("cablesim/CableRobot-v0", "iol-lmpc", 5.0),
    "brachiation": ("cablesim/Brachiation-v0", "swing-rti", 20.0),
}
EVAL_SEEDS = range(5000, 5005)  # seeds no test uses


def expert_return(env_id: str, controller: str, duration: float) -> float:
    env = gym.make(env_id, duration=duration)
    policy = cablesim.envs.expert(env, controller)
    totals = []
    for seed in EVAL_SEEDS:
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            obs, reward, terminated, truncated, _ = env.step(policy(obs))
            total, done = total + reward, terminated or truncated
        totals.append(total)
    return float(np.mean(totals))


def learned_return(model, normalize, env_id: str, duration: float) -> float:
    env = gym.make(env_id, duration=duration)
    totals = []
    for seed in EVAL_SEEDS:
        obs, _ = env.reset(seed=seed)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(normalize.normalize_obs(obs[None]), deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action[0])
            total, done = total + reward, terminated or truncated
        totals.append(total)
    return float(np.mean(totals))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", choices=sorted(ENVS), required=True)
    parser.add_argument("--steps", type=int, default=200_000, help="the budget of environment steps")
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default="runs/bench")
    args = parser.parse_args()
    if args.steps < 1 or args.num_envs < 1:
        parser.error("--steps and --num-envs must be >= 1")
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

        from cablesim.envs.sb3 import StableBaselinesVecEnv
    except ImportError as exc:
        print(f"train_ppo: {exc}; pip install 'cablesim[rl]'", file=sys.stderr)
        return 2
    env_id, controller, duration = ENVS[args.env]
    curve: list[tuple[int, float]] = []

    class Curve(BaseCallback):
        def _on_rollout_end(self) -> None:
            episodes = [e["r"] for e in self.model.ep_info_buffer]
            if episodes:
                curve.append((self.num_timesteps, float(np.mean(episodes))))

        def _on_step(self) -> bool:
            return True

    venv = StableBaselinesVecEnv(env_id, args.num_envs, seed=args.seed, duration=duration)
    venv = VecNormalize(VecMonitor(venv), gamma=0.99)
    model = PPO("MlpPolicy", venv, seed=args.seed, verbose=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=args.steps, callback=Curve())
    train_s = time.perf_counter() - start
    venv.training = False
    final = learned_return(model, venv, env_id, duration)
    reference = expert_return(env_id, controller, duration)
    row = {
        "env": env_id, "expert": controller, "budget_steps": args.steps, "num_envs": args.num_envs,
        "seed": args.seed, "train_s": train_s, "curve": curve, "ppo_return": final,
        "expert_return": reference, "eval_seeds": list(EVAL_SEEDS),
    }  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"ppo_{args.env}.json").write_text(json.dumps(row, indent=2))
    lines = [
        f"PPO (Stable-Baselines3 defaults, VecNormalize) on {args.num_envs} threaded environments, "
        f"seed {args.seed}; returns are means over seeds {EVAL_SEEDS.start}-{EVAL_SEEDS.stop - 1}, "
        f"{duration:g} s episodes.",
        "",
        "| environment | budget (steps) | training time (s) | PPO return (deterministic) | "
        f"expert ({controller}) return | last rollouts' mean return |",
        "|---|---|---|---|---|---|",
        f"| {env_id} | {args.steps} | {train_s:.0f} | {final:.1f} | {reference:.1f} | "
        f"{curve[-1][1] if curve else float('nan'):.1f} |",
    ]
    print(write_table(f"train_ppo_{args.env}", lines, out, ("gymnasium", "stable-baselines3", "torch")))
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 3.6), layout="constrained")
    if curve:
        ax.plot(*zip(*curve, strict=True), label="PPO: mean return of the rollout's episodes")
    ax.axhline(reference, color="k", ls="--", label=f"expert ({controller})")
    ax.axhline(final, color="C1", ls=":", label="PPO at the end (deterministic)")
    ax.set(xlabel="environment steps", ylabel="episode return", title=f"PPO on {env_id}")
    ax.legend(fontsize=8)
    write_figure(f"train_ppo_{args.env}", fig, out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
