"""``hold``: cable tensions that cancel gravity and the current bias wrench (zero commanded
acceleration): u = J^-1 (C xd + D), paper 000 eq. (2) with xdd = 0. It knows nothing of cable
failures; the installed plugin is it wrapped by the recovery supervisor
(controllers/cable/plugins.py)."""

from __future__ import annotations

from dataclasses import dataclass

from cablesim.protocol import StepResult
from cablesim.robots.cable.dynamics import solve_small


@dataclass(frozen=True)
class HoldSettings:
    pass


class HoldController:
    robot = "cable"
    Settings = HoldSettings

    def __init__(self, model, settings: HoldSettings, period: float):
        self.model = model
        self.period = period

    def reset(self, observation) -> None:
        """Nothing to forget: each tick stands alone."""

    def step(self, obs) -> StepResult:
        jac = self.model.structure_matrix(obs.position, obs.rotation)
        u = solve_small(jac, self.model.bias(obs.rotation, obs.omega))
        return StepResult(command=u)
