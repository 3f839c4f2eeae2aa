"""``ctc-tdqp`` baseline, as CASPR users would build it: computed-torque control with PID in
task space (integral on the position and orientation errors, see ``loop_gains``), then the
tension distribution ``tension_distribution`` (controllers/cable/tension_distribution.py) on
[u_min, umax]; where it finds no tensions, the bounded least squares min ||J u - w||^2 s.t.
u_min <= u <= umax (scipy's lsq_linear)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.lazy import lazy_module
from cablesim.protocol import Status, StepResult
from cablesim.rotations import euler_rate_matrix, rotation_from_euler
from cablesim.setting_fields import setting
from controllers.cable.iol_pd import PidBaseline, PidSettings
from controllers.cable.tension_distribution import distribute

optimize = lazy_module("scipy.optimize")


@dataclass(frozen=True)
class CtcTdqpSettings(PidSettings):
    tension_min: float = setting(
        1.0, "lower bound of the tension distribution (keeps cables taut)", "N", 0.0, 1e4
    )


def _rotation_vector(rot: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation (world frame)."""
    c = np.clip((np.trace(rot) - 1) / 2, -1.0, 1.0)
    angle = np.arccos(c)
    skew = np.array([rot[2, 1] - rot[1, 2], rot[0, 2] - rot[2, 0], rot[1, 0] - rot[0, 1]])
    if angle < 1e-9:
        return 0.5 * skew
    return angle / (2 * np.sin(angle)) * skew


class CtcTdqpController(PidBaseline):
    Settings = CtcTdqpSettings

    def __init__(self, model, settings: CtcTdqpSettings, period: float):
        super().__init__(model, settings, period)
        umax, umin = model.params.tension_max, model.params.tension_min
        self.bounds = (np.maximum(umin, np.minimum(settings.tension_min, umax)), umax)

    def step(self, obs) -> StepResult:
        t_tick, obs = self.predicted(obs)
        pose, rate, acc = (a[0] for a in obs.reference.sample(obs.t))
        rot_ref = rotation_from_euler(pose[3:])
        e_ref = euler_rate_matrix(pose[3:])
        omega_ref = e_ref @ rate[3:]
        alpha_ref = e_ref @ acc[3:]  # neglects E_dot eta_dot of the reference (zero here)
        error = np.concatenate([pose[:3] - obs.position, _rotation_vector(rot_ref @ obs.rotation.T)])
        integral = self.integral.add(error)
        lin = acc[:3] + self.kd * (rate[:3] - obs.velocity) + self.kp * error[:3] + self.ki * integral[:3]
        ang = alpha_ref + self.kd * (omega_ref - obs.omega) + self.kp * error[3:] + self.ki * integral[3:]
        wrench = self.dyn.mass_matrix(obs.rotation) @ np.concatenate([lin, ang]) + self.dyn.bias(
            obs.rotation, obs.omega
        )
        jac = self.dyn.structure_matrix(obs.position, obs.rotation)
        found = distribute(self.method, jac, wrench, *self.bounds)
        if found.feasible:
            u, status, detail, iterations = found.tensions, Status.OK, str(self.method), found.iterations
        else:
            sol = optimize.lsq_linear(jac, wrench, bounds=self.bounds, method="bvls", tol=1e-10)
            u, detail, iterations = sol.x, str(sol.message), int(sol.nit)
            status = Status.OK if sol.success else Status.FAILED
        residual = float(np.linalg.norm(jac @ u - wrench))
        self.in_flight.record(t_tick, u)
        return StepResult(
            command=self.actuator.command(u),
            cost=residual,
            status=status,
            detail=detail,
            solver_iterations=iterations,
        )
