"""Gymnasium environments of the installed robots (``pip install 'cablesim[gym]'``), registered
on import: every robot's ``gym_tasks`` (``cablesim/CableRobot-v0``, ``cablesim/Brachiation-v0``),
each a :class:`cablesim.envs.env.CablesimEnv` on the robot's task, with a native vector
environment (:class:`cablesim.envs.vector.CablesimVectorEnv`) as its ``vector_entry_point``.
:func:`expert` makes a controller plugin an expert policy of an environment; :func:`make_vec`
is ``gymnasium.make_vec`` with typed errors."""

from __future__ import annotations

from cablesim.rendering import prefer_headless_gl

prefer_headless_gl()  # before MuJoCo is imported: an rgb_array render works headless

import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

from cablesim.errors import SettingsError  # noqa: E402
from cablesim.robots import available_robots, load_robot  # noqa: E402


def _register() -> None:
    for name in available_robots():
        for env_id, task in load_robot(name).gym_tasks.items():
            if env_id not in gym.registry:
                gym.register(
                    env_id,
                    entry_point="cablesim.envs.env:CablesimEnv",
                    vector_entry_point="cablesim.envs.vector:CablesimVectorEnv",
                    kwargs={"task": task},
                )


_register()


def expert(env: gym.Env, controller: str) -> Callable[[np.ndarray], np.ndarray]:
    """``policy(obs) -> action``: the controller plugin's command for the environment's current
    state, as a normalized action. The controller sees the robot's own observation (as in
    ``cablesim run``: the observation vector is not used), is built on the nominal model and
    warmed up as ``cablesim run`` does, and is reset at each new episode; it offers its whole
    answer to the environment, so that an expert rollout's trace equals ``cablesim run``'s."""
    from dataclasses import replace

    from cablesim.envs.env import CablesimEnv
    from cablesim.runs import build_controller, resolve

    base = env.unwrapped
    if not isinstance(base, CablesimEnv):
        raise SettingsError(f"expert() needs a cablesim environment, not {type(base).__name__}")
    settings = resolve(base.scenario, controller, base.sets)
    ctrl = build_controller(replace(base.plant, settings=settings))
    seen: dict[str, int | None] = {"episode": None}

    def policy(observation: np.ndarray) -> np.ndarray:
        if seen["episode"] != base.episode:
            ctrl.reset(base.reset_observation)
            seen["episode"] = base.episode
        start = time.perf_counter()
        result = ctrl.step(base.observation)
        wall = time.perf_counter() - start
        action = base.normalize(result.command)
        base.offer(action, result, wall)
        return action

    return policy


VECTORIZATION_MODES = ("vector_entry_point", "sync", "async")


def make_vec(env_id: str, num_envs: int = 1, vectorization_mode: str = "vector_entry_point", **kwargs):
    """``gymnasium.make_vec`` with cablesim's typed errors: an unknown ``vectorization_mode`` or
    a ``num_envs`` below 1 raises :class:`~cablesim.errors.SettingsError` naming it (Gymnasium's
    own raises a ValueError). ``vector_entry_point`` (the default) is
    :class:`cablesim.envs.vector.CablesimVectorEnv`."""
    if vectorization_mode not in VECTORIZATION_MODES:
        raise SettingsError(
            f"vectorization_mode {vectorization_mode!r} is unknown; "
            f"expected one of {', '.join(VECTORIZATION_MODES)}"
        )
    from cablesim.envs.vector import check_num_envs

    check_num_envs(num_envs)  # Gymnasium's sync and async modes would take 0
    return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode=vectorization_mode, **kwargs)


__all__ = ["expert", "make_vec"]
