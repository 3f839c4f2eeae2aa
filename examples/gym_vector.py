"""Eight cable robots at once, each with its own platform mass drawn at every reset: the native
vector environment (``pip install '.[gym]'``), stepped with every cable at half its bound for 1 s."""

import gymnasium as gym
import numpy as np

import cablesim.envs  # noqa: F401  (registers the environments)

envs = gym.make_vec(
    "cablesim/CableRobot-v0",
    num_envs=8,
    vectorization_mode="vector_entry_point",
    duration=1.0,
    randomize={"plant.mass": (8.0, 12.0)},
)
obs, info = envs.reset(seed=0)
print("masses drawn (kg):", np.round(info["randomized"]["plant.mass"], 2).tolist())
hold = np.zeros(envs.action_space.shape, dtype=np.float32)  # every cable at half its bound
left, lasted = 0, 0
for _ in range(101):  # 1 s at the 10 ms period, and the step that would reset
    obs, rewards, terminated, truncated, info = envs.step(hold)
    left, lasted = left + int(terminated.sum()), lasted + int(truncated.sum())
print(f"episodes ended: {left} left the anchors' box, {lasted} lasted 1 s")
envs.close()
