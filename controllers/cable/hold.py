"""``hold``: cable tensions that cancel gravity and the current bias wrench (zero commanded
acceleration): u = J^-1 (C xd + D), paper 000 eq. (2) with xdd = 0."""

from __future__ import annotations

from dataclasses import dataclass

from cablesim.protocol import StepResult
from cablesim.robots.cable.dynamics import solve_small
from controllers.cable.cable_failure import RecoveryHandover


@dataclass(frozen=True)
class HoldSettings:
    pass


class HoldController:
    robot = "cable"
    Settings = HoldSettings

    def __init__(self, model, settings: HoldSettings, period: float):
        self.model = model
        self.period = period
        self.recovery = RecoveryHandover(model, period)

    def reset(self, observation) -> None:
        self.recovery.reset()

    def step(self, obs) -> StepResult:
        if self.recovery.engaged(obs):  # a slack cable (controllers/cable/cable_failure.py)
            return self.recovery.step(obs)
        jac = self.model.structure_matrix(obs.position, obs.rotation)
        u = solve_small(jac, self.model.bias(obs.rotation, obs.omega))
        return StepResult(command=u)
