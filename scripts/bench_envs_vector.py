"""Steps per second of the vectorised environments against one environment, as ratios in one
run (medians of interleaved repeats): ``gymnasium.make_vec(ID, num_envs=N,
vectorization_mode="vector_entry_point")`` at N = 4 and 16 on the default thread pool (and on
one thread, to show what the threads add), against ``gymnasium.make(ID)`` stepped alone. Both
take the same fixed mid-range action and autoreset. "Physics alone" is ``mj_step`` over the
same N ``MjData``, serially and on the same number of threads: the most the threads can give.
Aim: the cable environment at N = 16 gives >= 1.7x one environment's steps per second.
Writes ``OUT/bench_envs_vector.json`` and ``OUT/bench_envs_vector.md``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
from bench_report import write_table

import cablesim.envs  # noqa: F401  (registers the environments)
from cablesim.envs.vector import default_threads

ENVS = ("cablesim/CableRobot-v0", "cablesim/Brachiation-v0")
SIZES = (4, 16)
EPISODE_S = 5.0


def single_rate(env_id: str, steps: int) -> float:
    env = gym.make(env_id, duration=EPISODE_S)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, dtype=np.float32)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    rate = steps / (time.perf_counter() - start)
    env.close()
    return rate


def vector_rate(env_id: str, n: int, steps: int, threads: int | None) -> float:
    envs = gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", duration=EPISODE_S, threads=threads
    )
    envs.reset(seed=0)
    actions = np.zeros(envs.action_space.shape, dtype=np.float32)
    calls = max(1, steps // n)
    start = time.perf_counter()
    for _ in range(calls):
        envs.step(actions)
    rate = calls * n / (time.perf_counter() - start)
    envs.close()
    return rate


def physics_ratio(env_id: str, n: int, steps: int) -> float:
    """Physics alone: N plants' tick intervals on the pool against the same serially."""
    env = gym.make(env_id, duration=EPISODE_S)
    env.reset(seed=0)
    base = env.unwrapped
    model, n_sub = base.model, base.stepper.n_sub
    datas = [mujoco.MjData(model) for _ in range(n)]
    for data in datas:
        mujoco.mj_copyData(data, model, base.data)
    threads = default_threads(n)
    shards = [datas[i::threads] for i in range(threads)]
    calls = max(1, steps // n)

    def shard(group):
        for data in group:
            mujoco.mj_step(model, data, n_sub)

    def serial():
        for data in datas:
            mujoco.mj_step(model, data, n_sub)

    with ThreadPoolExecutor(threads) as pool:

        def pooled():
            for future in [pool.submit(shard, g) for g in shards]:
                future.result()

        serial_s = pooled_s = 0.0
        for _ in range(max(1, calls // 10)):  # interleaved in blocks of 10 calls
            t0 = time.perf_counter()
            for _ in range(10):
                serial()
            t1 = time.perf_counter()
            for _ in range(10):
                pooled()
            serial_s, pooled_s = serial_s + t1 - t0, pooled_s + time.perf_counter() - t1
    return serial_s / pooled_s


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="runs/bench")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=4000, help="environment steps per measurement")
    args = parser.parse_args()
    rows = []
    for env_id in ENVS:
        steps = args.steps if "Cable" in env_id else args.steps // 4
        single_rate(env_id, 200), vector_rate(env_id, 4, 200, None)  # warm
        for n in SIZES:
            singles, pooled, one_thread, ratios, ratios_one, physics = [], [], [], [], [], []
            for _ in range(args.repeats):  # interleaved: the single environment beside each
                s = single_rate(env_id, steps)
                v = vector_rate(env_id, n, steps, None)
                v1 = vector_rate(env_id, n, steps, 1)
                singles.append(s), pooled.append(v), one_thread.append(v1)
                ratios.append(v / s), ratios_one.append(v1 / s)
                physics.append(physics_ratio(env_id, n, steps))
            rows.append({
                "env": env_id, "num_envs": n, "threads": default_threads(n),
                "single_steps_per_s": statistics.median(singles),
                "vector_steps_per_s": statistics.median(pooled),
                "vector_one_thread_steps_per_s": statistics.median(one_thread),
                "vector_x_single": statistics.median(ratios),
                "vector_one_thread_x_single": statistics.median(ratios_one),
                "physics_alone_x": statistics.median(physics),
                "ratios": ratios,
            })  # fmt: skip
            print(rows[-1], file=sys.stderr)
    lines = [
        f"Median of {args.repeats} interleaved repeats; {args.steps} steps per measurement (the "
        "brachiator a quarter); the fixed mid-range action; episodes of 5 s with autoreset.",
        "",
        "| environment | N | threads | one env steps/s | vector steps/s | vector (x one) | "
        "vector, 1 thread (x one) | physics alone (x serial) | aim |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        aim = ">= 1.7" if "Cable" in r["env"] and r["num_envs"] == 16 else ""
        lines.append(
            f"| {r['env']} | {r['num_envs']} | {r['threads']} | {r['single_steps_per_s']:.0f} | "
            f"{r['vector_steps_per_s']:.0f} | {r['vector_x_single']:.2f} | "
            f"{r['vector_one_thread_x_single']:.2f} | {r['physics_alone_x']:.2f} | {aim} |"
        )
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_envs_vector.json").write_text(json.dumps(rows, indent=2))
    print(write_table("bench_envs_vector", lines, out, ("gymnasium",)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
