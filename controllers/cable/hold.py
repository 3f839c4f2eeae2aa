"""``hold``: cable tensions that cancel gravity and the current bias wrench (zero commanded
acceleration): u = J^-1 (C xd + D), paper 000 eq. (2) with xdd = 0."""

from __future__ import annotations

from dataclasses import dataclass

from cablesim.protocol import StepResult
from cablesim.robots.cable.dynamics import solve_small
from controllers.cable.cable_failure import any_failed, hold_what_it_can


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
        pass

    def step(self, obs) -> StepResult:
        if any_failed(obs):  # a slack cable: hold what the others can (controllers/cable/cable_failure.py)
            return hold_what_it_can(self.model, obs)
        jac = self.model.structure_matrix(obs.position, obs.rotation)
        u = solve_small(jac, self.model.bias(obs.rotation, obs.omega))
        return StepResult(command=u)
