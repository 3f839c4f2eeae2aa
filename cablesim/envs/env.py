"""The Gymnasium environment of a robot's task, on the same plant, robot adapter and loop as
``cablesim run``: one ``step`` is one controller tick of the scenario's period
(:class:`cablesim.loop.Stepper`), an episode lasts the scenario's duration (truncated), and the
task ends it early (terminated).

``gym.make(ID, scenario=..., duration=..., settings={...}, randomize={...})`` takes the
scenario names, duration and ``"section.key"`` settings of :func:`cablesim.run`; ``randomize``
maps settings to ``(low, high)`` ranges drawn uniformly at every ``reset`` from the episode's
seeded generator (domain randomization on the plant settings that exist; ``reset``'s
``info["randomized"]`` holds the values drawn, as the run resolved them). The action, in
[-1, 1] per actuator, maps linearly onto the actuators' ``ctrlrange`` read from the compiled
model; an action outside is clipped (as Gymnasium's MuJoCo environments do) and counted in
``info["clipped_actions"]``. ``record=True`` keeps the episode's trace (``env.trace()``,
``env.metrics()``: the arrays and metrics of ``cablesim run``). ``plant.compute_latency`` applies
as in a run: ``measured`` takes the policy's own time (from the last ``step`` or ``reset``
returning to this call), and a step whose latency overruns the period runs the busy ticks
after it, holding the command (their rewards summed), so the next observation is the first
the robot's computer could take.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Mapping
from dataclasses import asdict
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from cablesim.api import assignments
from cablesim.errors import ScenarioError, SettingsError
from cablesim.loop import RunOutcome, Stepper, busy_result
from cablesim.protocol import StepResult
from cablesim.runs import Plant, build_plant, resolve


def commands_of(actions: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Actions in [-1, 1] (clipped there) mapped linearly onto [low, high]; any leading shape."""
    clipped = np.clip(actions.astype(float), -1.0, 1.0)
    return low + (clipped + 1.0) * 0.5 * (high - low)


def load_task(path: str):
    module, _, name = path.partition(":")
    return getattr(importlib.import_module(module), name)


class CablesimEnv(gym.Env):
    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        task: str,
        scenario: str | None = None,
        duration: float | None = None,
        settings: Mapping[str, Any] | None = None,
        randomize: Mapping[str, tuple[float, float]] | None = None,
        render_mode: str | None = None,
        record: bool = False,
        width: int = 480,
        height: int = 360,
    ):
        self.task = load_task(task)()
        self.scenario = scenario or self.task.default_scenario
        self.duration = duration
        self.sets = assignments(settings)
        self.randomize = dict(randomize or {})
        for key, bounds in self.randomize.items():
            try:
                low, high = (float(b) for b in bounds)
            except (TypeError, ValueError):
                raise SettingsError(f"randomize {key}: {bounds!r} is not a (low, high) pair") from None
            if not (np.isfinite(low) and np.isfinite(high) and low <= high):
                raise SettingsError(f"randomize {key}: ({low}, {high}) is not a finite range low <= high")
        if render_mode not in (None, "rgb_array"):
            raise SettingsError(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        self.render_mode, self.width, self.height, self.record = render_mode, width, height, record
        resolved = resolve(self.scenario, None, self.sets)  # the typed errors of cablesim.run
        for key in self.randomize:
            try:
                resolve(self.scenario, None, [*self.sets, f"{key}={self.randomize[key][0]!r}"])
            except SettingsError as exc:
                raise SettingsError(f"randomize {key}: {exc}") from None
        if resolved.scenario.robot != self.task.robot:
            raise ScenarioError(
                f"scenario '{self.scenario}' is of the {resolved.scenario.robot} robot; "
                f"this environment drives the {self.task.robot} robot"
            )
        self.plant = self._build(self._draw(np.random.default_rng(0)), 0)
        self.episode = 0
        self._renderer: Any = None  # mujoco.Renderer, or cablesim.rendering.ContextRenderer
        ctrl = self.plant.model.actuator_ctrlrange
        self.low, self.high = ctrl[:, 0].copy(), ctrl[:, 1].copy()
        n = len(self.low)
        self.action_space = spaces.Box(-1.0, 1.0, (n,), dtype=np.float32)
        low, high = self.task.observation_bounds(self)
        self.observation_space = spaces.Box(
            np.asarray(low, dtype=np.float32), np.asarray(high, dtype=np.float32), dtype=np.float32
        )

    # -- the plant -------------------------------------------------------------------------
    def _draw(self, rng: np.random.Generator) -> list[str]:
        """The settings of an episode: the fixed ones and a draw of each randomized one (kept in
        ``self.drawn``, as the run resolves it: to 12 significant digits)."""
        self.drawn = {key: float(f"{rng.uniform(lo, hi):.12g}") for key, (lo, hi) in self.randomize.items()}
        return [*self.sets, *(f"{key}={value!r}" for key, value in self.drawn.items())]

    def _build(self, sets: list[str], seed: int) -> Plant:
        return build_plant(resolve(self.scenario, None, sets), self.duration, seed)

    @property
    def model(self) -> mujoco.MjModel:
        return self.plant.model

    @property
    def data(self) -> mujoco.MjData:
        return self.plant.data

    @property
    def robot(self):
        return self.plant.robot

    def normalize(self, command: np.ndarray) -> np.ndarray:
        """A command in the actuators' units as an action (outside [-1, 1] when out of range)."""
        return (2.0 * (np.asarray(command, dtype=float) - self.low) / (self.high - self.low) - 1.0).astype(
            np.float32
        )

    # -- gymnasium -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        run_seed = seed if seed is not None else int(self.np_random.integers(2**32))
        self.plant = self._build(self._draw(self.np_random), run_seed)
        self.seed_used = run_seed
        p = self.plant
        self.n_ticks = int(round(p.duration / p.period))
        p.robot.reset(p.data)
        self.sink = None
        if self.record:
            from cablesim.sinks.trace import TraceSink

            self.sink = TraceSink(None, self.info_dict())
            self.sink.open(p.model, p.data, p.robot, self.n_ticks, p.period)
        self.stepper = Stepper(
            p.model, p.data, p.robot, p.period, [self.sink] if self.sink else [], p.disturbances
        )
        self.reset_observation = p.robot.observe(p.data)  # what the loop resets a controller with
        self.observation = p.robot.observe(p.data)
        self.k = 0
        self.clipped = 0
        self.offered: tuple[np.ndarray, StepResult, float] | None = None
        self.episode += 1
        self._closed = False
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        self.task.reset(self)
        driver = self.stepper.driver  # the plant's compute model, as the loop applies it
        self._measured = driver is not None and driver.compute.mode == "measured"
        self._returned = time.perf_counter()
        info = {"t": float(p.data.time), "seed": run_seed, "randomized": dict(self.drawn)}
        return self.task.observe(self), info

    def offer(self, action: np.ndarray, result: StepResult, wall: float) -> None:
        """A controller's full answer for the next step (:func:`cablesim.envs.expert`): used as
        the tick's result when the next action is exactly ``action``, so the trace equals
        ``cablesim run``'s."""
        self.offered = (np.array(action, dtype=np.float32), result, wall)

    def step(self, action):
        if self._closed:
            raise gym.error.ResetNeeded("the episode has ended: call reset()")
        a = np.asarray(action, dtype=np.float32).reshape(self.action_space.shape)
        offered, self.offered = self.offered, None
        outside = int(np.count_nonzero((a < -1.0) | (a > 1.0)))
        if offered is not None and np.array_equal(offered[0], a):
            result, wall = offered[1], offered[2]
        else:
            result = StepResult(commands_of(a, self.low, self.high))
            wall = time.perf_counter() - self._returned if self._measured else 0.0  # the policy's time
        return self.step_command(result, wall, outside)

    def step_command(self, result: StepResult, wall: float, outside: int):
        """``step`` once the action is a command: ``result`` applied for the tick, computed in
        ``wall`` s, with ``outside`` action entries clipped (the vector environment maps the
        actions of all its environments at once and enters here)."""
        before, tick, events, busy = self.advance_command(result, wall, outside)
        reward = float(self.task.reward(self, before, tick))
        terminated = bool(self.task.terminated(self))
        for _ in range(busy - 1):  # the computer is busy: no observation, the command held
            if terminated or self.k >= self.n_ticks:
                break
            tick = self.stepper.advance(self.k, before, busy_result(result, self.k - 1), 0.0, busy=True)
            self.k += 1
            events += tick.events
            reward += float(self.task.reward(self, before, tick))
            terminated = bool(self.task.terminated(self))
        if busy > 1:
            self.observation = self.robot.observe(self.data)  # the first the computer can take
        truncated, info = self.conclude(terminated, events)
        return self.task.observe(self), reward, terminated, truncated, info

    def advance_command(self, result: StepResult, wall: float, outside: int):
        """The tick's physics and the robot's next observation: (the observation before, the
        tick, its events, the ticks the compute latency keeps the controller busy)."""
        if self._closed:
            raise gym.error.ResetNeeded("the episode has ended: call reset()")
        self.clipped += outside
        before = self.observation
        tick = self.stepper.advance(self.k, before, result, wall)
        self.k += 1
        busy = self.stepper.busy_ticks()  # plant.compute_latency: ticks the command takes to land
        self.observation = self.robot.observe(self.data)
        return before, tick, list(tick.events), busy

    def conclude(self, terminated: bool, events: list) -> tuple[bool, dict]:
        """After the step's ticks: whether the episode is truncated, and the step's info."""
        truncated = self.k >= self.n_ticks and not terminated
        if terminated or truncated:
            self._finish()
        self._returned = time.perf_counter()
        return truncated, {"t": float(self.data.time), "clipped_actions": self.clipped, "tick_events": events}

    def _finish(self) -> None:
        self._closed = True
        if self.sink is not None:
            self.sink.close(RunOutcome(self.k, self.k * self.plant.period, 0.0))

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            from cablesim.rendering import open_renderer

            model = self.model
            self._renderer = open_renderer(model, self.height, self.width)
            names = [model.camera(i).name for i in range(model.ncam)]
            camera = self.robot.display.video_camera
            self._camera = camera if camera in names else -1
        renderer = self._renderer
        renderer.update_scene(self.data, camera=self._camera)
        return renderer.render()

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- the episode as a run --------------------------------------------------------------
    def info_dict(self) -> dict:
        r, p = self.plant.settings, self.plant
        return {
            "scenario": r.scenario.name,
            "robot": r.scenario.robot,
            "controller": "gymnasium",
            "controller_settings": {},
            "plant": asdict(r.plant),
            "task": asdict(r.task),
            "period_s": p.period,
            "timestep_s": float(p.model.opt.timestep),
            "duration_s": p.duration,
            "seed": self.seed_used,
        }

    def trace(self) -> dict[str, np.ndarray]:
        """The ended episode's trace (``record=True``), the arrays of ``trace.npz``."""
        if self.sink is None or not self._closed:
            raise SettingsError("a trace needs record=True and an ended episode")
        return self.sink.arrays

    def metrics(self) -> dict:
        """The ended episode's metrics (``record=True``), as ``metrics.json`` has them."""
        self.trace()
        assert self.sink is not None  # trace() has checked
        return self.sink.metrics
