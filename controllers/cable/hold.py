"""``hold``: cable tensions that cancel gravity and the current bias wrench (zero commanded
acceleration): J u = C xd + D, paper 000 eq. (2) with xdd = 0 (u = J^-1 (C xd + D) with six
cables, ``tension_distribution`` with more). It knows nothing of cable failures; the installed
plugin is it wrapped by the recovery supervisor (controllers/cable/plugins.py)."""

from __future__ import annotations

from dataclasses import dataclass

from cablesim.protocol import StepResult
from controllers.cable.tension_distribution import Method, distribute, distribution_setting


@dataclass(frozen=True)
class HoldSettings:
    tension_distribution: Method = distribution_setting()


class HoldController:
    robot = "cable"
    Settings = HoldSettings

    def __init__(self, model, settings: HoldSettings, period: float):
        self.model = model
        self.period = period
        self.method = settings.tension_distribution
        self.bounds = (model.params.tension_min, model.params.tension_max)

    def reset(self, observation) -> None:
        """Nothing to forget: each tick stands alone."""

    def step(self, obs) -> StepResult:
        jac = self.model.structure_matrix(obs.position, obs.rotation)
        found = distribute(self.method, jac, self.model.bias(obs.rotation, obs.omega), *self.bounds)
        return StepResult(command=found.tensions)
