"""A controller of your own in a few lines: gravity compensation plus a PD on the pose, for the
cable robot, registered in this process (no entry point) and run on the paper's scenario."""

from dataclasses import dataclass

import numpy as np

import cablesim
from cablesim.protocol import StepResult
from cablesim.setting_fields import setting


@dataclass(frozen=True)
class PdSettings:
    kp: float = setting(400.0, "stiffness on the pose error", "1/s^2", 0.0, 1e6)
    kd: float = setting(40.0, "damping on the pose rate error", "1/s", 0.0, 1e4)


class GravityPd:
    robot = "cable"  # the robot it drives
    Settings = PdSettings  # every field is a --set controller.KEY

    def __init__(self, model, settings: PdSettings, period: float):
        self.model, self.settings = model, settings  # model: the analytic CableRobotDynamics

    def reset(self, observation) -> None:
        pass

    def step(self, obs) -> StepResult:
        ref, rate_ref, _ = obs.reference.sample(np.array([obs.t]))
        error = ref[0] - obs.pose
        wrench = self.model.mass_matrix(obs.rotation) @ (
            self.settings.kp * error + self.settings.kd * (rate_ref[0] - obs.pose_rate)
        )
        jac = self.model.structure_matrix(obs.position, obs.rotation)
        tensions = np.linalg.solve(jac, wrench + self.model.bias(obs.rotation, obs.omega))
        return StepResult(command=np.clip(tensions, 0.0, None), cost=float(error @ error))


cablesim.register_controller("gravity-pd", GravityPd)
run = cablesim.run("cable-seed", controller="gravity-pd", settings={"controller.kp": 900.0})
print(f"gravity-pd: settled position RMS {run.metrics['position_rms_settled_m'] * 1e3:.3f} mm")
