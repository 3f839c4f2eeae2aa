"""Cost of the Gymnasium environments against the loop they wrap, as ratios in one run: env
steps per second (the expert policy of a trivial controller, ``hold`` / ``zero``, stepping the
environment) against ``cablesim run`` ticks per second with the same controller on the same
scenario, each the median of interleaved repeats. Aim: the environment costs at most 1.3x the
loop. Writes ``OUT/bench_envs.json`` and ``OUT/bench_envs.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import gymnasium as gym
from bench_report import write_table

import cablesim
import cablesim.envs

CASES = (  # env id, scenario, controller, seconds
    ("cablesim/CableRobot-v0", "cable-seed", "hold", 5.0),
    ("cablesim/Brachiation-v0", "brachiation-traverse", "zero", 10.0),
)


def loop_rate(scenario: str, controller: str, seconds: float) -> float:
    """Ticks per second of the loop (its own wall time, warm-up excluded)."""
    run = cablesim.run(scenario, controller=controller, duration=seconds)
    return run.metrics["ticks"] / run.metrics["wall_time_s"]


def env_rate(env_id: str, scenario: str, controller: str, seconds: float) -> float:
    """Steps per second of the environment driven by the controller as its expert."""
    env = gym.make(env_id, scenario=scenario, duration=seconds)
    policy = cablesim.envs.expert(env, controller)
    obs, _ = env.reset(seed=0)
    steps, done = 0, False
    start = time.perf_counter()
    while not done:
        obs, _, terminated, truncated, _ = env.step(policy(obs))
        steps += 1
        done = terminated or truncated
    return steps / (time.perf_counter() - start)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    rows = []
    for env_id, scenario, controller, seconds in CASES:
        loops, envs, ratios = [], [], []
        loop_rate(scenario, controller, 1.0), env_rate(env_id, scenario, controller, 1.0)  # warm
        for _ in range(args.repeats):  # interleaved: the baseline beside each repeat
            loop, env = (
                loop_rate(scenario, controller, seconds),
                env_rate(env_id, scenario, controller, seconds),
            )
            loops.append(loop)
            envs.append(env)
            ratios.append(loop / env)
        rows.append({
            "env": env_id, "scenario": scenario, "controller": controller, "seconds": seconds,
            "loop_ticks_per_s": statistics.median(loops), "env_steps_per_s": statistics.median(envs),
            "env_cost_x_loop": statistics.median(ratios),
        })  # fmt: skip
    lines = [
        f"Median of {args.repeats} interleaved repeats.",
        "",
        "| environment | scenario / controller | loop ticks/s | env steps/s | env cost (x loop) | aim |",
        "|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['env']} | {r['scenario']} / {r['controller']} | {r['loop_ticks_per_s']:.0f} | "
            f"{r['env_steps_per_s']:.0f} | {r['env_cost_x_loop']:.2f} | <= 1.3 |"
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_envs.json").write_text(json.dumps(rows, indent=2))
    print(write_table("bench_envs", lines, out, ("gymnasium",)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
