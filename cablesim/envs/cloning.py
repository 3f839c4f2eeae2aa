"""Behaviour cloning from an MPC expert: the learned baseline of the environments.

:func:`demonstrations` rolls the expert (:func:`cablesim.envs.expert`, a controller plugin) out
on seeded, optionally randomized episodes and keeps each step's observation vector and the
expert's action. :func:`clone` fits scikit-learn's ``MLPRegressor`` (inputs and outputs
standardized; by default a 64 x 64 tanh network fitted with L-BFGS, which reaches the precision
that a cable robot's tensions need where Adam stops about 100x short) to them, and
:func:`evaluate` runs any policy ``obs -> action`` on other seeds and returns each episode's
return and the robot's own metrics (those of ``cablesim run``).

With ``dagger_rounds`` > 0, :func:`clone` aggregates data as DAgger does (Ross, Gordon and
Bagnell 2011): each round runs the current clone, asks the expert what it would do in every
state the clone visits, adds those labels, and refits. The expert is run beside the clone from
the same observations, so its own state (observer, plan) follows the plant as the clone drives
it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from cablesim.envs import expert
from cablesim.errors import SettingsError

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass
class Demonstrations:
    """Observation vectors (n, d) and the expert's actions (n, a), clipped to [-1, 1]."""

    observations: np.ndarray
    actions: np.ndarray
    returns: list[float] = field(default_factory=list)

    def __add__(self, other: Demonstrations) -> Demonstrations:
        return Demonstrations(
            np.concatenate([self.observations, other.observations]),
            np.concatenate([self.actions, other.actions]),
            self.returns + other.returns,
        )


def _episodes(
    env_id: str, controller: str, seeds: Iterable[int], env_kwargs: Mapping[str, Any], driver, noise: float
):
    """Per step of each seeded episode: (observation, expert action, reward). ``driver`` (a
    policy) chooses the action applied where given, else the expert's own is; ``noise`` adds
    Gaussian noise of that standard deviation to the applied action (drawn from the seed)."""
    env = gym.make(env_id, **env_kwargs)
    teacher = expert(env, controller)
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        rng = np.random.default_rng([int(seed), 77])
        done = False
        while not done:
            label = np.clip(teacher(obs), -1.0, 1.0)
            action = label if driver is None else driver(obs)
            if noise > 0:
                action = np.clip(action + rng.normal(0.0, noise, action.shape), -1.0, 1.0).astype(np.float32)
            next_obs, reward, terminated, truncated, _ = env.step(action)
            yield seed, obs, label, float(reward)
            obs, done = next_obs, terminated or truncated
    env.close()


def demonstrations(
    env_id: str,
    controller: str,
    seeds: Iterable[int],
    driver: Policy | None = None,
    noise: float = 0.0,
    **env_kwargs: Any,
) -> Demonstrations:
    """The expert's labelled steps on each seed's episode (the expert drives unless ``driver``;
    ``noise`` perturbs the applied action, as DART does, so that the labels cover the states
    around the expert's path: Laskey et al. 2017)."""
    if not (np.isfinite(noise) and noise >= 0):
        raise SettingsError(f"noise must be finite and >= 0, got {noise}")
    observations, actions, returns = [], [], {}  # type: list[np.ndarray], list[np.ndarray], dict[int, float]
    for seed, obs, label, reward in _episodes(env_id, controller, seeds, env_kwargs, driver, noise):
        observations.append(obs)
        actions.append(label)
        returns[seed] = returns.get(seed, 0.0) + reward
    if not observations:
        raise SettingsError("demonstrations: no seeds given")
    return Demonstrations(
        np.asarray(observations, dtype=np.float32),
        np.asarray(actions, dtype=np.float32),
        list(returns.values()),
    )


class ClonedPolicy:
    """``policy(obs) -> action``: the fitted network, its output clipped to [-1, 1]."""

    def __init__(self, model, action_dim: int):
        self.model, self.action_dim = model, action_dim

    def __call__(self, observation: np.ndarray) -> np.ndarray:
        out = self.model.predict(np.asarray(observation, dtype=np.float64).reshape(1, -1))
        return np.clip(out.reshape(self.action_dim), -1.0, 1.0).astype(np.float32)


@dataclass
class CloningReport:
    """What :func:`clone` did: samples per round and the fitting time."""

    samples: list[int]
    fit_s: float


def _fit(
    data: Demonstrations, hidden: tuple[int, ...], seed: int, max_iter: int, solver: str
) -> ClonedPolicy:
    from sklearn.compose import TransformedTargetRegressor
    from sklearn.neural_network import MLPRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    if solver == "lbfgs":  # full-batch quasi-Newton: the precision a tension map needs
        network = MLPRegressor(
            hidden_layer_sizes=hidden,
            activation="tanh",
            solver="lbfgs",
            max_iter=max_iter,
            max_fun=10 * max_iter,
            tol=1e-12,
            random_state=seed,
        )
    elif solver == "adam":
        network = MLPRegressor(
            hidden_layer_sizes=hidden,
            max_iter=max_iter,
            early_stopping=True,
            n_iter_no_change=15,
            random_state=seed,
        )
    else:
        raise SettingsError(f"solver must be 'lbfgs' or 'adam', got {solver!r}")
    model = TransformedTargetRegressor(
        regressor=make_pipeline(StandardScaler(), network), transformer=StandardScaler()
    )
    targets = data.actions.astype(np.float64)
    model.fit(data.observations.astype(np.float64), targets[:, 0] if targets.shape[1] == 1 else targets)
    return ClonedPolicy(model, data.actions.shape[1])


def clone(
    env_id: str,
    controller: str,
    seeds: Iterable[int],
    dagger_rounds: int = 0,
    noise: float = 0.0,
    hidden: tuple[int, ...] = (64, 64),
    solver: str = "lbfgs",
    seed: int = 0,
    max_iter: int = 3000,
    **env_kwargs: Any,
) -> tuple[ClonedPolicy, CloningReport]:
    """Fit a clone of ``controller`` on the episodes of ``seeds`` (then ``dagger_rounds``
    rounds of DAgger on the same seeds, each adding the expert's labels of the clone's own
    states; ``noise`` as in :func:`demonstrations`). Deterministic for the same arguments."""
    seeds = [int(s) for s in seeds]
    if dagger_rounds < 0:
        raise SettingsError(f"dagger_rounds must be >= 0, got {dagger_rounds}")
    start = time.perf_counter()
    data = demonstrations(env_id, controller, seeds, noise=noise, **env_kwargs)
    samples = [len(data.actions)]
    policy = _fit(data, hidden, seed, max_iter, solver)
    for _ in range(dagger_rounds):
        data = data + demonstrations(env_id, controller, seeds, driver=policy, noise=noise, **env_kwargs)
        samples.append(len(data.actions))
        policy = _fit(data, hidden, seed, max_iter, solver)
    return policy, CloningReport(samples, time.perf_counter() - start)


def evaluate(env_id: str, policy: Policy | str | None, seeds: Iterable[int], **env_kwargs: Any) -> list[dict]:
    """Each seed's episode under ``policy`` (a controller's name: its expert; None: uniform
    random actions from the seed): its return, steps and the robot's metrics (``record=True``)."""
    env = gym.make(env_id, record=True, **env_kwargs)
    if isinstance(policy, str):
        policy = expert(env, policy)
    rows = []
    for seed in seeds:
        obs, _ = env.reset(seed=int(seed))
        env.action_space.seed(int(seed))
        total, steps, done = 0.0, 0, False
        while not done:
            action = env.action_space.sample() if policy is None else policy(obs)
            obs, reward, terminated, truncated, _ = env.step(action)
            total, steps, done = total + float(reward), steps + 1, terminated or truncated
        metrics = env.unwrapped.metrics()  # type: ignore[attr-defined]  # a CablesimEnv's
        rows.append({"seed": int(seed), "return": total, "steps": steps, **metrics})
    env.close()
    return rows
