"""A snapped cable on the plant (``plant.cable_failure``) and its detection by the robot: the
failure zeroes the cable's motor gain on the first tick at or after its time (one
``cable_failure`` event), and the robot detects a cable whose winch pulled but whose tension
sensor reads nothing, latched until the run is reset."""

from __future__ import annotations

import mujoco
import numpy as np


class CableFailure:
    """``CableFailure(model, failure)``: ``failure`` is (cable index from 0, time) or None (then
    nothing fails and nothing is watched)."""

    def __init__(self, model: mujoco.MjModel, failure: tuple[int, float] | None, m: int | None = None):
        self.model = model
        self.failure = failure
        self.m = model.nu if m is None else m  # the cables' tension actuators are the first m
        self.gain = model.actuator_gainprm[:, 0].copy()
        self.reset()

    @property
    def watched(self) -> bool:
        """Whether the robot watches for slack cables (only a configured failure can slacken one)."""
        return self.failure is not None

    def reset(self) -> None:
        self.model.actuator_gainprm[:, 0] = self.gain
        self.failed = np.zeros(self.m, dtype=bool)  # detected slack cables (latched)
        self.in_plant = False
        self.events: list[dict] = []

    def inject(self, data: mujoco.MjData) -> None:
        """On the first tick at or after the failure's time: its motor pulls no more."""
        if self.failure is None or self.in_plant or data.time < self.failure[1] - 1e-9:
            return
        cable = self.failure[0]
        self.model.actuator_gainprm[cable, 0] = 0.0
        self.in_plant = True
        self.events.append({"t": float(data.time), "kind": "cable_failure", "cable": cable + 1})

    def detect(self, data: mujoco.MjData, tensions: np.ndarray) -> None:
        """A cable whose winch pulled (ctrl >= 1 N over the last physics step: the command in
        effect, which a loop delay holds back) but whose tension sensor reads nothing has gone
        slack."""
        self.failed |= (data.ctrl[: self.m] >= 1.0) & (np.abs(tensions) < 1e-9)

    def take_events(self) -> list[dict]:
        events, self.events = self.events, []
        return events
