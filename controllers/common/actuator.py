"""Actuator-response compensation (``controller.actuator_response``). An actuator whose level
follows its command as level_k = level_(k-1) + k (command_k - level_(k-1)) once per tick
(``plant.tension_response`` / ``plant.torque_response``; below 1 a first-order lag, above 1 an
overshoot) is inverted: to bring the level to the value the controller wants, it is sent

    command_k = level_(k-1) + (wanted_k - level_(k-1)) / k,

clamped to the actuator's range (then the level lags by what the clamp withheld). The level is
followed from the commands sent, by the same law, from the first command (which sets it); the
controller never reads the plant's settings: a user sets ``controller.actuator_response`` to the
response of the actuators, ``plant.*_response`` in simulation. For k >= 1 the command lies
between the level and the wanted value, so the clamp never acts and the inversion is exact."""

from __future__ import annotations

import numpy as np


class ActuatorInverse:
    def __init__(self, response: float, lo, hi):
        self.response = float(response)
        self.lo, self.hi = np.asarray(lo, float), np.asarray(hi, float)
        self.level: np.ndarray | None = None

    def reset(self) -> None:
        self.level = None

    def command(self, wanted) -> np.ndarray:
        """What to send so that the level becomes ``wanted`` (as near as the range allows);
        with k = 1, ``wanted`` itself, as it is."""
        if self.response == 1.0:
            return np.asarray(wanted, float)
        wanted = np.clip(np.asarray(wanted, float), self.lo, self.hi)
        if self.level is None:
            self.level = wanted.copy()
            return wanted
        sent = np.clip(self.level + (wanted - self.level) / self.response, self.lo, self.hi)
        self.level = self.level + self.response * (sent - self.level)
        return sent
