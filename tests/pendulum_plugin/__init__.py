"""A third robot, defined only under tests/: a 1-DOF pendulum with a holding controller.

It registers through the ``cablesim.robots`` and ``cablesim.controllers`` entry-point groups
(the test writes their metadata), and nothing in ``cablesim/`` names it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from cablesim.figures import SIZE_IN, finish, plt
from cablesim.protocol import Display, Marker, OverlayLine, Panel, RobotBase, Scenario, Series, StepResult


@dataclass(frozen=True)
class PendulumPlant:
    mass: float | None = None  # kg


@dataclass(frozen=True)
class PendulumTask:
    initial_angle: float = 0.6  # rad from hanging straight down


@dataclass
class PendulumObservation:
    t: float
    angle: float
    rate: float


class PendulumRobot(RobotBase):
    name = "pendulum"
    Plant = PendulumPlant
    Task = PendulumTask
    trace_schema = {
        "angle": "hinge angle (rad)",
        "rate": "its rate (rad/s)",
        "tip_xyz": "the bob in the world (m)",
        "const_torque_limit": "N m",
    }
    display = Display(
        panels=(Panel("/pendulum", "angle (rad)", (Series("/pendulum/angle", "angle", "angle", 0),)),),
        markers=(Marker("/world/tip", "tip_xyz", (230, 80, 70), 0.03, trail=True, video=True),),
        overlay=(OverlayLine("angle {:+.3f} rad", "angle", 0),),
        video_camera="front",
        eye=(0.0, -2.5, 0.0),
        look_at=(0.0, 0.0, -0.3),
    )
    scenarios = (
        Scenario(
            name="pendulum-hold",
            description="hold the pendulum where it starts",
            robot="pendulum",
            duration=1.0,
            default_controller="pendulum-hold",
            period=0.01,
            task=PendulumTask(),
            plant=PendulumPlant(),
        ),
    )
    summary_keys = ("angle_drift_max_rad",)  # the run summary shows the robot's own metric

    @classmethod
    def model_path(cls, task=None) -> Path:
        return Path(__file__).with_name("pendulum.xml")

    @classmethod
    def edit_spec(cls, spec, task, plant, rng) -> None:
        if plant is not None and plant.mass is not None:
            spec.body("rod").mass = plant.mass

    @classmethod
    def analytic_model(cls, model):
        return {"mgl": float(model.body("rod").mass[0] * 9.81 * 0.5)}

    def __init__(self, model, task, plant=None, nominal=None, rng=None):
        self.model, self.task = model, task
        self._tip = model.site("tip").id

    def reset(self, data) -> None:
        mujoco.mj_resetData(self.model, data)
        data.qpos[0] = self.task.initial_angle
        mujoco.mj_forward(self.model, data)

    def observe(self, data) -> PendulumObservation:
        return PendulumObservation(float(data.time), float(data.qpos[0]), float(data.qvel[0]))

    def apply(self, data, command) -> np.ndarray:
        limit = self.model.actuator_ctrlrange[0, 1]
        data.ctrl[0] = np.clip(command[0], -limit, limit)
        return data.ctrl.copy()

    def trace_row(self, data, obs) -> dict:
        return {
            "angle": np.array([obs.angle]),
            "rate": np.array([obs.rate]),
            "tip_xyz": data.site_xpos[self._tip].copy(),
        }

    def constants(self) -> dict:
        return {"const_torque_limit": np.asarray(self.model.actuator_ctrlrange[0, 1])}

    def prediction_points(self, obs, prediction):
        return np.asarray(prediction)

    @classmethod
    def metrics(cls, trace) -> dict:
        angle = trace["angle"][:, 0]
        return {"angle_drift_max_rad": float(np.max(np.abs(angle - angle[0])))}

    @classmethod
    def figures(cls, trace, metrics, out: Path) -> list[Path]:
        fig, ax = plt.subplots(figsize=SIZE_IN, constrained_layout=True)
        ax.plot(trace["t"], trace["angle"][:, 0], label="angle")
        return [finish(fig, ax, metrics, "time (s)", "angle (rad)", "Pendulum", out / "angle.png")]


@dataclass(frozen=True)
class HoldSettings:
    pass


class PendulumHold:
    """Cancels gravity where the pendulum is: torque = m g l sin(angle)."""

    robot = "pendulum"
    Settings = HoldSettings

    def __init__(self, model, settings, period):
        self.mgl = model["mgl"]

    def reset(self, observation) -> None:
        pass

    def step(self, obs) -> StepResult:
        torque = self.mgl * np.sin(obs.angle)
        tip = 0.5 * np.array([np.sin(obs.angle), 0.0, -np.cos(obs.angle)])
        return StepResult(np.array([torque]), cost=0.0, prediction=np.array([tip, tip]))
