"""A cablesim vector environment as a Stable-Baselines3 ``VecEnv`` (``pip install
'cablesim[rl]'``), so that SB3's algorithms train on the threaded environments directly.

SB3 resets an ended environment in the same step and keeps its last observation in
``info["terminal_observation"]`` (and ``info["TimeLimit.truncated"]``): that is the
``same_step`` autoreset of :class:`cablesim.envs.vector.CablesimVectorEnv`, which this wraps.
"""

from __future__ import annotations

from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env.base_vec_env import VecEnv
except ImportError as exc:  # the optional extra
    raise ImportError("cablesim.envs.sb3 needs Stable-Baselines3: pip install 'cablesim[rl]'") from exc

from cablesim.envs.vector import CablesimVectorEnv


class StableBaselinesVecEnv(VecEnv):
    """``num_envs`` environments of ``env_id`` (the keywords of ``gymnasium.make``)."""

    def __init__(self, env_id: str, num_envs: int, seed: int = 0, **env_kwargs: Any):
        import gymnasium as gym

        self.vector = gym.make_vec(
            env_id,
            num_envs=num_envs,
            vectorization_mode="vector_entry_point",
            autoreset_mode="same_step",
            **env_kwargs,
        )
        base = self.vector.unwrapped
        assert isinstance(base, CablesimVectorEnv)
        self.base = base
        self._seed = seed
        self._actions: np.ndarray | None = None
        super().__init__(num_envs, base.single_observation_space, base.single_action_space)

    def reset(self):
        seeds = [s if s is not None else self._seed + i for i, s in enumerate(self._seeds)]
        obs, _ = self.base.reset(seed=seeds)
        self._reset_seeds()
        self._seed += self.num_envs  # the next reset of all, if any, starts new episodes
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32)

    def step_wait(self):
        assert self._actions is not None
        obs, rewards, terminated, truncated, info = self.vector.step(self._actions)
        infos: list[dict] = [{} for _ in range(self.num_envs)]
        final = info.get("final_obs", np.empty(0))
        for i in np.flatnonzero(terminated | truncated):
            infos[i]["terminal_observation"] = final[i]
            infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return obs, rewards.astype(np.float32), terminated | truncated, infos

    def close(self) -> None:
        self.vector.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.base.envs[i], attr_name) for i in self._get_indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        for i in self._get_indices(indices):
            setattr(self.base.envs[i], attr_name, value)

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        return [
            getattr(self.base.envs[i], method_name)(*method_args, **method_kwargs)
            for i in self._get_indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False for _ in self._get_indices(indices)]

    def get_images(self):
        return list(self.base.render() or [])
