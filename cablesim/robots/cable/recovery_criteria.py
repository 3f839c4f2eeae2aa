"""What a recovery from a snapped cable has to achieve: one definition, read by the failure
metrics (:mod:`cablesim.robots.cable.failure_metrics`), the robustness battery's success
criterion and the recovery's own bounds and rest test (controllers/cable/recovery_*.py)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RecoveryCriteria:
    excursion_m: float = 0.2  # the largest excursion from the position at the failure until rest
    tilt_deg: float = 15.0  # the largest tilt after the failure
    rest_s: float = 3.0  # at rest within this long of the failure
    rest_speed: float = 0.01  # m/s: "at rest" is a linear speed below this ...
    rest_angular_speed: float = 0.05  # rad/s: ... and an angular speed below this ...
    rest_hold_s: float = 0.5  # ... held this long
    lost_tilt_deg: float = 30.0  # tilted beyond this the platform is lost

    def still(self, velocity: np.ndarray, omega: np.ndarray) -> np.ndarray:
        """Whether each row of linear and angular velocities is still (at rest once held)."""
        return (np.linalg.norm(velocity, axis=-1) < self.rest_speed) & (
            np.linalg.norm(omega, axis=-1) < self.rest_angular_speed
        )


RECOVERY = RecoveryCriteria()
