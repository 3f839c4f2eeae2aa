"""``zero``: no torque on the brachiation robot's shoulder (a passive swing)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.protocol import StepResult


@dataclass(frozen=True)
class ZeroSettings:
    pass


class ZeroTorqueController:
    robot = "brachiation"
    Settings = ZeroSettings

    def __init__(self, model, settings: ZeroSettings, period: float):
        self.period = period

    def reset(self, observation) -> None:
        pass

    def step(self, obs) -> StepResult:
        return StepResult(command=np.zeros(1), cost=0.0)
