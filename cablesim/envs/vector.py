"""N environments of one robot's task stepped as one native Gymnasium ``VectorEnv``
(``gymnasium.make_vec(ID, num_envs=N, vectorization_mode="vector_entry_point")``).

Each sub-environment is a :class:`cablesim.envs.env.CablesimEnv` (its own plant, robot adapter
and seeded generator), so a sub-environment's trajectory equals a single environment's with the
same seed. One ``step`` steps all N on a pool of ``threads`` threads (default: the CPUs this
process may use, at most N): MuJoCo releases the GIL inside ``mj_step``, so one environment's
physics runs while another's Python (observation, reward, adapter) holds the interpreter.
The results are gathered in environment order, whatever the threads' timing, so a run is
deterministic.

Autoreset follows Gymnasium's modes (``autoreset_mode``): ``next_step`` (the default; the step
after an episode ends resets that environment, ignores its action and returns reward 0),
``same_step`` (reset at once; the last observation and info in ``info["final_obs"]`` and
``info["final_info"]``) and ``disabled`` (reset through ``options={"reset_mask": mask}``).
``reset(seed=s)`` seeds environment i with ``s + i``; a list gives each its own seed. With
``randomize``, every environment draws its own values at each of its resets; ``info
["randomized"]`` holds them (a key per setting, masked per environment as Gymnasium's vector
infos are).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from cablesim.envs.env import CablesimEnv, commands_of
from cablesim.errors import SettingsError
from cablesim.protocol import StepResult

MODES = {
    "next_step": AutoresetMode.NEXT_STEP,
    "same_step": AutoresetMode.SAME_STEP,
    "disabled": AutoresetMode.DISABLED,
}


def autoreset_mode_of(value: str | AutoresetMode) -> AutoresetMode:
    """The Gymnasium mode of ``value`` (its name here or Gymnasium's enum, or its value)."""
    if isinstance(value, AutoresetMode):
        return value
    text = str(value)
    for name, mode in MODES.items():
        if text in (name, mode.value):
            return mode
    raise SettingsError(f"autoreset_mode {value!r} is unknown; expected one of {', '.join(MODES)}")


def check_num_envs(num_envs) -> int:
    """``num_envs`` as an int >= 1, or the typed error naming it."""
    if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer) or num_envs < 1:
        raise SettingsError(f"num_envs must be an integer >= 1, got {num_envs!r}")
    return int(num_envs)


def default_threads(num_envs: int) -> int:
    available = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(1, min(num_envs, available))


class CablesimVectorEnv(VectorEnv):
    """``num_envs`` sub-environments of ``task``; every other keyword is
    :class:`~cablesim.envs.env.CablesimEnv`'s (scenario, duration, settings, randomize,
    render_mode, width, height)."""

    def __init__(
        self,
        num_envs: int,
        task: str,
        threads: int | None = None,
        autoreset_mode: str | AutoresetMode = "next_step",
        **env_kwargs: Any,
    ):
        check_num_envs(num_envs)
        if threads is not None and (not isinstance(threads, int | np.integer) or threads < 1):
            raise SettingsError(f"threads must be an integer >= 1, got {threads!r}")
        if env_kwargs.pop("record", False):
            raise SettingsError("record=True keeps one episode's trace: use a single environment")
        self.autoreset_mode = autoreset_mode_of(autoreset_mode)
        self.metadata = {**CablesimEnv.metadata, "autoreset_mode": self.autoreset_mode}
        self.num_envs = int(num_envs)
        self.envs = [CablesimEnv(task=task, **env_kwargs) for _ in range(self.num_envs)]
        first = self.envs[0]
        if first.plant.settings.plant.compute_latency == "measured":
            raise SettingsError(
                "plant.compute_latency=measured times one policy per environment; a vector "
                "environment's policy is batched: give a fixed latency in seconds"
            )
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.threads = int(threads) if threads is not None else default_threads(self.num_envs)
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        self._shards = [range(i, self.num_envs, self.threads) for i in range(self.threads)]
        self._task_many = self._many_task(first)
        # each environment's actuator ranges (read from its compiled model once, as it does)
        self._lows = np.array([env.low for env in self.envs])
        self._highs = np.array([env.high for env in self.envs])
        space = self.single_observation_space  # a Box: the batch is one array
        self._observations = np.zeros((self.num_envs, *tuple(space.shape or ())), dtype=space.dtype)
        self._env_obs: list[Any] = [None] * self.num_envs
        self._rewards = np.zeros(self.num_envs, dtype=np.float64)
        self._terminations = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncations = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset_envs = np.zeros(self.num_envs, dtype=np.bool_)

    @staticmethod
    def _many_task(env: CablesimEnv):
        """The task's class where it answers for many environments at once and no step can
        span busy ticks (a compute latency longer than the period); else None."""
        task = type(env.task)
        if not all(hasattr(task, m) for m in ("observe_many", "reward_many", "terminated_many")):
            return None
        latency = env.plant.settings.plant.latency()
        return task if latency is None or latency <= env.plant.period else None

    # -- the threads -----------------------------------------------------------------------
    def _each(self, work) -> list:
        """``work(i)`` for every environment, on the pool; the answers in environment order."""
        if self._pool is None:
            return [work(i) for i in range(self.num_envs)]
        answers: list = [None] * self.num_envs

        def shard(indices: range) -> None:
            for i in indices:
                answers[i] = work(i)

        for future in [self._pool.submit(shard, indices) for indices in self._shards]:
            future.result()  # re-raises a sub-environment's error here
        return answers

    # -- gymnasium -------------------------------------------------------------------------
    def reset(self, *, seed: int | Sequence[int | None] | None = None, options: dict | None = None):
        if seed is None:
            seeds: list[int | None] = [None] * self.num_envs
        elif isinstance(seed, int | np.integer):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
            if len(seeds) != self.num_envs:
                raise SettingsError(f"reset: {len(seeds)} seeds for num_envs={self.num_envs}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(self.num_envs, dtype=np.bool_)
        else:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_ or not mask.any():
                raise SettingsError(
                    f"reset_mask must be a bool array of shape ({self.num_envs},) with a True, got {mask!r}"
                )
        self._terminations[mask] = self._truncations[mask] = self._autoreset_envs[mask] = False

        def reset_one(i: int):
            return self.envs[i].reset(seed=seeds[i], options=options) if mask[i] else None

        infos: dict[str, Any] = {}
        for i, answer in enumerate(self._each(reset_one)):
            if answer is not None:
                self._env_obs[i], info = answer
                infos = self._add_info(infos, info, i)
        np.stack(self._env_obs, out=self._observations)
        return self._observations.copy(), infos

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float32)
        if actions.shape != self.action_space.shape:
            raise SettingsError(f"actions of shape {actions.shape}; expected {self.action_space.shape}")
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._autoreset_envs.any():
            ended = np.flatnonzero(self._autoreset_envs).tolist()
            raise SettingsError(f"environments {ended} have ended: reset them (options={{'reset_mask': m}})")

        envs = self.envs
        commands = commands_of(actions, self._lows, self._highs)  # all at once: a single env's arithmetic
        outside = np.count_nonzero((actions < -1.0) | (actions > 1.0), axis=1).tolist()

        if self._task_many is not None:
            return self._step_many(commands, outside)

        def step_one(i: int):
            env = envs[i]
            if mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
                obs, info = env.reset()
                return obs, 0.0, False, False, info, None
            obs, reward, terminated, truncated, info = env.step_command(
                StepResult(commands[i]), 0.0, outside[i]
            )
            final = None
            if mode == AutoresetMode.SAME_STEP and (terminated or truncated):
                final = {"final_obs": obs, "final_info": info}
                obs, info = env.reset()
            return obs, reward, terminated, truncated, info, final

        infos: dict[str, Any] = {}
        for i, (obs, reward, terminated, truncated, info, final) in enumerate(self._each(step_one)):
            self._env_obs[i] = obs
            self._rewards[i], self._terminations[i], self._truncations[i] = reward, terminated, truncated
            if final is not None:
                infos = self._add_info(infos, final, i)
            infos = self._add_info(infos, info, i)
        return self._batch(infos)

    def _step_many(self, commands: np.ndarray, outside: list[int]):
        """``step`` where the task answers for many environments at once: the physics and the
        robot's observation on the threads, then the task's reward, end and observation vector
        over all the environments that stepped, in one call each."""
        envs, mode, task = self.envs, self.autoreset_mode, self._task_many
        n = self.num_envs

        def advance_one(i: int):
            if mode == AutoresetMode.NEXT_STEP and self._autoreset_envs[i]:
                return None, envs[i].reset()
            return envs[i].advance_command(StepResult(commands[i]), 0.0, outside[i]), None

        answers = self._each(advance_one)
        stepped = [i for i, (advanced, _) in enumerate(answers) if advanced is not None]
        infos: dict[str, Any] = {}
        self._rewards[:] = 0.0
        self._terminations[:] = self._truncations[:] = False
        if stepped:
            group = [envs[i] for i in stepped]
            befores = [answers[i][0][0] for i in stepped]
            ticks = [answers[i][0][1] for i in stepped]
            self._rewards[stepped] = task.reward_many(group, befores, ticks)
            self._terminations[stepped] = task.terminated_many(group)
            observations = task.observe_many(group)
            t, clipped = np.zeros(n), np.zeros(n, dtype=np.int64)
            events = np.full(n, None, dtype=object)
            mask = np.zeros(n, dtype=np.bool_)
            for j, i in enumerate(stepped):
                truncated, info = envs[i].conclude(bool(self._terminations[i]), answers[i][0][2])
                self._truncations[i] = truncated
                self._env_obs[i] = observations[j]
                if mode == AutoresetMode.SAME_STEP and (truncated or self._terminations[i]):
                    infos = self._add_info(infos, {"final_obs": observations[j], "final_info": info}, i)
                    self._env_obs[i], reset_info = envs[i].reset()
                    infos = self._add_info(infos, reset_info, i)
                    continue
                t[i], clipped[i], events[i], mask[i] = (
                    info["t"],
                    info["clipped_actions"],
                    info["tick_events"],
                    True,
                )
            for key, values in (("t", t), ("clipped_actions", clipped), ("tick_events", events)):
                if mask.any():
                    if key in infos:  # reset infos of this step have it too
                        infos[key][mask], infos[f"_{key}"][mask] = values[mask], True
                    else:
                        infos[key], infos[f"_{key}"] = values, mask.copy()
        for i, (advanced, reset) in enumerate(answers):
            if advanced is None:
                self._env_obs[i], info = reset
                infos = self._add_info(infos, info, i)
        return self._batch(infos)

    def _batch(self, infos: dict[str, Any]):
        """The step's answer from the environments' own: batched, and who resets next."""
        np.stack(self._env_obs, out=self._observations)
        self._autoreset_envs = self._terminations | self._truncations
        return (
            self._observations.copy(),
            self._rewards.copy(),
            self._terminations.copy(),
            self._truncations.copy(),
            infos,
        )

    def render(self):
        """Each environment's frame (``render_mode="rgb_array"``), as a tuple."""
        if self.render_mode != "rgb_array":
            return None
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs: Any) -> None:
        for env in self.envs:
            env.close()
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None
