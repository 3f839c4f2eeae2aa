"""What a robot's Gymnasium task defines on top of the shared environment
(:class:`cablesim.envs.env.CablesimEnv`): its default scenario, the observation vector and its
space, the reward, and when an episode ends early. Actions are the robot's commands,
normalized to [-1, 1] over the actuators' ``ctrlrange`` of the compiled model.

A task may also define ``observe_many(envs)``, ``reward_many(envs, befores, ticks)`` and
``terminated_many(envs)`` (static methods over a list of environments, arrays of N rows) for
the vector environment; each row must equal the single environment's answer to the bit."""

from __future__ import annotations

from typing import Any, ClassVar, Protocol

import numpy as np


class EnvTask(Protocol):
    robot: ClassVar[str]  # the registered robot it drives
    default_scenario: ClassVar[str]

    def observation_bounds(self, env: Any) -> tuple[np.ndarray, np.ndarray]:
        """The observation vector's finite bounds (low, high): its space (float32)."""
        ...

    def reset(self, env: Any) -> None:
        """A new episode starts at ``env.observation`` (the robot's observation)."""
        ...

    def observe(self, env: Any) -> np.ndarray:
        """The observation vector of ``env.observation`` (and ``env.data`` where needed)."""
        ...

    def reward(self, env: Any, before: Any, tick: Any) -> float:
        """The reward of the tick from observation ``before`` to ``env.observation``."""
        ...

    def terminated(self, env: Any) -> bool:
        """Whether the episode ends here (the task failed for good)."""
        ...
