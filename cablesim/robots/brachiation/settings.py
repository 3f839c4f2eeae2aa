"""Settings of the brachiation robot (``--set plant.KEY`` / ``task.KEY``), their MjSpec edits,
and its scenarios (paper 001, section V)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from cablesim.protocol import Scenario
from cablesim.settings import require

THETA_JOINTS = ("theta1", "theta2", "theta3")


@dataclass(frozen=True)
class BrachiationPlant:
    """Perturbations of the simulated plant; the controller's model stays nominal."""

    arm_mass: float | None = None  # kg, each arm
    body_mass: float | None = None  # kg
    friction: float | None = None  # N m s/rad, every viscous friction coefficient

    def __post_init__(self):
        require(self.arm_mass is None or self.arm_mass > 0, "arm_mass must be > 0")
        require(self.body_mass is None or self.body_mass > 0, "body_mass must be > 0")
        require(self.friction is None or self.friction >= 0, "friction must be >= 0")


@dataclass(frozen=True)
class BrachiationTask:
    """Initial pose, target and catch rule of a brachiation run."""

    initial_theta: tuple[float, ...] = (-3 * np.pi / 4, -np.pi / 2, np.pi / 4)
    grasp_step: float = 0.7  # m, target grasp point ahead of the fixed hand along the line
    catch_line_tolerance: float = 0.02  # m, free hand at most this far from the line
    catch_target_radius: float | None = None  # m, and this close to the target point (None: off)
    catch_min_advance: float = 0.3  # m, free hand at least this far ahead of the fixed hand
    catch_min_interval: float = 0.5  # s since the last switch
    max_grasps: int = 1000  # stop switching after this many grasps

    def __post_init__(self):
        require(len(self.initial_theta) == 3, "initial_theta needs 3 angles")
        require(self.grasp_step > 0, "grasp_step must be > 0")
        require(self.catch_line_tolerance > 0, "catch_line_tolerance must be > 0")
        require(
            self.catch_target_radius is None or self.catch_target_radius > 0,
            "catch_target_radius must be > 0",
        )
        require(self.catch_min_advance >= 0, "catch_min_advance must be >= 0")
        require(self.catch_min_interval >= 0, "catch_min_interval must be >= 0")

    def catch_rule(self) -> dict:
        keys = (
            "catch_line_tolerance",
            "catch_target_radius",
            "catch_min_advance",
            "catch_min_interval",
            "grasp_step",
        )
        return {k: asdict(self)[k] for k in keys}


def edit_plant(spec: mujoco.MjSpec, plant: BrachiationPlant) -> None:
    """Plant perturbations as MjSpec edits (the joints' damping is the friction, see the MJCF)."""
    if plant.arm_mass is not None:
        spec.body("arm_1").mass = plant.arm_mass
        spec.body("arm_2").mass = plant.arm_mass
    if plant.body_mass is not None:
        spec.body("body").mass = plant.body_mass
    if plant.friction is not None:
        for name in THETA_JOINTS:
            spec.joint(name).damping = [plant.friction, 0.0, 0.0]


SIM1_THETA = (-3 * np.pi / 4, -np.pi / 2, np.pi / 4)
SIM2_THETA = (-np.pi, 0.0, np.pi / 2)

SCENARIOS = (
    Scenario(
        "brachiation-sim1",
        "paper 001 section V, simulation 1: theta = (-3pi/4, -pi/2, pi/4), paper NMPC",
        "brachiation",
        20.0,
        "nmpc",
        0.1,
        BrachiationTask(initial_theta=SIM1_THETA),
        BrachiationPlant(),
        controller_overrides={"preset": "paper"},
    ),
    Scenario(
        "brachiation-sim2",
        "paper 001 section V, simulation 2: stretched, theta = (-pi, 0, pi/2), paper NMPC",
        "brachiation",
        20.0,
        "nmpc",
        0.1,
        BrachiationTask(initial_theta=SIM2_THETA),
        BrachiationPlant(),
        controller_overrides={"preset": "paper"},
    ),
    Scenario(
        "brachiation-traverse",
        "continuous brachiation for 60 s from the sim-1 pose, strict catch rule (5 cm)",
        "brachiation",
        60.0,
        "nmpc",
        0.02,
        BrachiationTask(initial_theta=SIM1_THETA, catch_target_radius=0.05),
        BrachiationPlant(),
    ),
)
