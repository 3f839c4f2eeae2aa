"""The cable robot as a Gymnasium environment: a random policy against the LMPC as an expert
policy, their episode returns (``pip install '.[gym]'``)."""

import gymnasium as gym

import cablesim.envs


def episode_return(env, policy, seed: int = 0) -> float:
    obs, _ = env.reset(seed=seed)
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += reward
        done = terminated or truncated
    return total


env = gym.make("cablesim/CableRobot-v0", duration=2.0)
env.action_space.seed(0)
random_return = episode_return(env, lambda obs: env.action_space.sample())
expert_return = episode_return(env, cablesim.envs.expert(env, "iol-lmpc"))
print(f"random policy return {random_return:.1f}")
print(f"iol-lmpc expert return {expert_return:.1f}")
