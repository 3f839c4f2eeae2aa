"""Plant disturbances every robot's ``Plant`` settings share (``--set plant.KEY``), seeded by
``--seed``, and the driver that applies them in the loop:

* ``sensor_noise``: white noise of this standard deviation on every coordinate and rate the
  controller observes, in SI units (m, rad, m/s, rad/s); each robot says what it perturbs
  (docs/sweeps.md, "Plant disturbances"). The trace keeps the true state.
* ``delay``: the loop delay. A command reaches the actuators ``delay`` seconds after its tick
  (a whole number of physics steps); until the first one arrives, the first is held. For the
  loop this equals a measurement delay of the same length; the trace's state stays the true
  state at the tick.
* the actuators' response and noise (each robot names its own settings, ``plant.torque_*`` of
  the brachiation robot, ``plant.tension_*`` of the cable robot, through
  :meth:`PlantDisturbances.actuator`): per control tick the actuator's level follows the
  (clamped) command as ``level_k = level_{k-1} + k (command_k - level_{k-1})`` (first-order for
  0 < k < 1, overshooting for 1 < k <= 2, exact for k = 1; it starts at the first command), and
  white noise of the given standard deviation is added to what it delivers, which is clamped to
  the actuator's ``ctrlrange``. The trace keeps the command (``ctrl``) and what the actuator
  delivered (``ctrl_actuator``); a delay then holds the latter back.
* ``compute_latency``, ``compute_speed``: the controller's compute time in the loop. ``none``
  (the default): a tick's command acts from its tick, however long it took. ``measured``: the
  command computed at tick k acts only once the tick's own wall time, divided by
  ``compute_speed`` (0.25: a computer 4x slower than this one), has passed in simulated time,
  rounded up to physics steps; ``SECONDS``: a fixed latency. The previous command holds until
  then (the first command is held before it, as with ``delay``), and ``delay`` comes on top.
  A tick whose latency exceeds the period delays the next observation to the first tick
  boundary after its command lands: the ticks between are *busy* (no new observation or
  command; the trace's ``compute_busy``). The trace records each tick's latency
  (``compute_latency_s``; NaN on busy ticks), the metrics its median, p99, max and the ticks
  that overran.
* ``push_force``, ``push_duration``, ``push_interval``: force pulses of this magnitude, in a
  random direction (the robot's ``push_axes``), on the robot's main body (``push_body``) at
  its centre of mass, lasting ``push_duration``; the gaps between pulse starts are uniform in
  [0.5, 1.5] ``push_interval``. Applied as the generalized force of that body force
  (``mj_applyFT`` into ``qfrc_applied``, what ``xfrc_applied`` would add), so the trace's
  ``qfrc_applied`` shows it.
"""

from __future__ import annotations

import collections
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.compute import compute_model
from cablesim.errors import SettingsError
from cablesim.setting_fields import keyword_or_seconds, setting


@dataclass(frozen=True)
class PlantDisturbances:
    sensor_noise: float = setting(
        0.0, "std of white noise on every observed coordinate and rate (SI units)", "m, rad, /s", 0.0, 10.0
    )
    delay: float = setting(0.0, "loop delay from a tick's command to the actuators", "s", 0.0, 1.0)
    push_force: float = setting(0.0, "magnitude of random force pulses on the main body", "N", 0.0, 1e4)
    push_duration: float = setting(0.1, "duration of each force pulse", "s", 0.0, 10.0, lo_open=True)
    push_interval: float = setting(
        1.0, "mean time between pulse starts (gaps uniform in [0.5, 1.5] of it)", "s", 0.0, 1e3, lo_open=True
    )
    compute_latency: str = setting(
        "none",
        "the controller's compute time in the loop: none (a command acts at its tick), measured "
        "(each tick's wall time / compute_speed) or a fixed latency in seconds",
        "s",
    )
    compute_speed: float = setting(
        1.0, "the target computer's speed against this one (0.25: 4x slower); scales measured", "", 0.0, 1e3,
        lo_open=True,
    )  # fmt: skip

    def __post_init__(self):
        self.latency()  # validates compute_latency

    def latency(self) -> float | str | None:
        """``compute_latency`` parsed: None (none), ``"measured"``, or a fixed latency in s."""
        parsed = keyword_or_seconds(self.compute_latency, ("none", "measured"), "compute_latency")
        return None if parsed == "none" else parsed

    def actuator(self) -> tuple[float, float]:
        """(noise std, response k) of the robot's actuators; (0, 1): ideal."""
        return 0.0, 1.0


@dataclass
class Pulse:
    start: float
    end: float
    force: np.ndarray  # world frame, N


def pulse_schedule(plant, axes: tuple[int, ...], duration: float, rng: np.random.Generator) -> list[Pulse]:
    pulses = []
    t = plant.push_interval * rng.uniform(0.5, 1.5)
    while t < duration:
        direction = np.zeros(3)
        direction[list(axes)] = rng.normal(size=len(axes))
        direction /= np.linalg.norm(direction)
        pulses.append(Pulse(t, t + plant.push_duration, plant.push_force * direction))
        t += plant.push_interval * rng.uniform(0.5, 1.5)
    return pulses


class DisturbanceDriver:
    """Applies the actuators' response, the compute latency, the delay and the pushes around
    each physics step; None when none is set."""

    @classmethod
    def create(cls, model, robot, duration: float, rng: np.random.Generator):
        plant = robot.plant
        if not isinstance(plant, PlantDisturbances):
            return None
        quiet = plant.delay <= 0 and plant.push_force <= 0 and plant.actuator() == (0.0, 1.0)
        if quiet and plant.latency() is None:
            return None
        return cls(model, robot, plant, duration, rng)

    def __init__(self, model, robot, plant: PlantDisturbances, duration: float, rng: np.random.Generator):
        self.model = model
        dt = model.opt.timestep
        steps = round(plant.delay / dt)
        if abs(steps * dt - plant.delay) > 1e-9:
            raise SettingsError(
                f"plant.delay={plant.delay:g} s is not a whole number of {dt:g} s physics steps"
            )
        self.delay = steps * dt
        self.compute = compute_model(plant, dt)
        self.latency = 0.0  # this tick's compute latency, whole physics steps
        self.busy = False  # this tick holds the last command: the controller is still computing
        self.queued = self.delay > 0 or not self.compute.instant
        self.queue: collections.deque[tuple[float, np.ndarray]] = collections.deque()  # (time due, ctrl)
        self.noise, self.response = plant.actuator()
        self.actuated = self.noise > 0 or self.response != 1.0
        self.level: np.ndarray | None = None  # the actuators' noiseless level
        self.rng = rng
        limited = model.actuator_ctrllimited.astype(bool)
        self.ctrl_lo = np.where(limited, model.actuator_ctrlrange[:, 0], -np.inf)
        self.ctrl_hi = np.where(limited, model.actuator_ctrlrange[:, 1], np.inf)
        self.in_effect: np.ndarray | None = None
        self.last_command: np.ndarray | None = None  # the last command queued
        self.pulses: list[Pulse] = []
        if plant.push_force > 0:
            if robot.push_body is None:
                raise SettingsError(f"the {robot.name} robot names no body to push (push_body)")
            self.body = model.body(robot.push_body).id
            self.pulses = pulse_schedule(plant, tuple(robot.push_axes), duration, rng)
        self.next_pulse = 0
        self._force = np.zeros(3)
        self._zero = np.zeros(3)
        self.pushing = False

    def held(self, data: mujoco.MjData) -> None:
        """A busy tick: no new command; what is in effect stays."""
        self.busy = True
        if self.in_effect is not None:
            data.ctrl[:] = self.in_effect

    def commanded(self, data: mujoco.MjData, t: float, wall: float = 0.0) -> None:
        """The robot has just written its command into ``data.ctrl``, computed in ``wall``
        seconds: the actuators respond to it, then the compute latency and the delay hold it
        back."""
        self.busy = False
        if self.actuated:
            command = data.ctrl.copy()
            level = command if self.level is None else self.level + self.response * (command - self.level)
            self.level = level
            noise = self.noise * self.rng.standard_normal(command.shape) if self.noise > 0 else 0.0
            data.ctrl[:] = np.clip(level + noise, self.ctrl_lo, self.ctrl_hi)
        self.latency = self.compute.latency(wall)
        if not self.queued:
            return
        ctrl = data.ctrl.copy()
        if self.in_effect is None:
            self.in_effect = ctrl.copy()
        self.queue.append((t + self.latency + self.delay, ctrl))
        self.last_command = ctrl
        data.ctrl[:] = self.in_effect

    def before_step(self, data: mujoco.MjData) -> None:
        t = data.time + 1e-9 * self.model.opt.timestep
        if self.queued:
            while self.queue and self.queue[0][0] <= t:
                self.in_effect = self.queue.popleft()[1]
            data.ctrl[:] = self.in_effect
        if self.pulses:
            pulses = self.pulses  # sorted in time: the next pulse is the only one to look at
            while self.next_pulse < len(pulses) and pulses[self.next_pulse].end <= t:
                self.next_pulse += 1
            pulse = pulses[self.next_pulse] if self.next_pulse < len(pulses) else None
            force = pulse.force if pulse is not None and pulse.start <= t else None
            if force is not None or self.pushing:
                data.qfrc_applied[:] = 0.0
                if force is not None:
                    mujoco.mj_applyFT(
                        self.model,
                        data,
                        force,
                        self._zero,
                        data.xipos[self.body],
                        self.body,
                        data.qfrc_applied,
                    )
                self.pushing = force is not None
                self._force = self._zero if force is None else force

    def row(self, data: mujoco.MjData) -> dict:
        out = {}
        if self.actuated:
            last = self.last_command if self.queued else None
            out["ctrl_actuator"] = (data.ctrl if last is None else last).copy()
        if self.queued:
            out["ctrl_in_effect"] = data.ctrl.copy()
        if not self.compute.instant:
            out["compute_latency_s"] = math.nan if self.busy else self.latency
            out["compute_busy"] = float(self.busy)
        if self.pulses:
            out["push_force"] = np.array(self._force, dtype=float)
            out["qfrc_applied"] = data.qfrc_applied.copy()
        return out
