"""``iol-pd`` baseline: input-output linearization with a PD outer loop (paper 000 §4),
v = y_ref'' + Kd (y_ref' - y') + Kp (y_ref - y), u = W^-1 (v - P) clipped to [0, umax]."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.protocol import Status, StepResult
from cablesim.settings import setting


@dataclass(frozen=True)
class IolPdSettings:
    natural_frequency: float = setting(
        8.0, "of each closed-loop output (Kp = w^2, Kd = 2 zeta w)", "rad/s", 0.0, 1e3, lo_open=True
    )
    damping_ratio: float = setting(1.0, "of each closed-loop output", "", 0.0, 100.0, lo_open=True)


def pd_gains(natural_frequency: float, damping_ratio: float) -> tuple[float, float]:
    """(Kp, Kd) of a critically shaped second-order error: Kp = w^2, Kd = 2 zeta w."""
    return natural_frequency**2, 2.0 * damping_ratio * natural_frequency


class IolPdController:
    robot = "cable"
    Settings = IolPdSettings

    def __init__(self, model, settings: IolPdSettings, period: float):
        self.dyn = model
        self.period = period
        self.kp, self.kd = pd_gains(settings.natural_frequency, settings.damping_ratio)

    def reset(self, observation) -> None:
        pass

    def step(self, obs) -> StepResult:
        pose, rate, acc = (a[0] for a in obs.reference.sample(obs.t))
        v = acc + self.kd * (rate - obs.pose_rate) + self.kp * (pose - obs.pose)
        drift, gain = self.dyn.output_affine(obs.pose, obs.pose_rate)
        raw = np.linalg.solve(gain, v - drift)
        u = np.clip(raw, 0.0, self.dyn.params.tension_max)
        clipped = bool(np.any(u != raw))
        return StepResult(
            command=u, status=Status.CLIPPED if clipped else Status.OK, extra={"clipped": float(clipped)}
        )
