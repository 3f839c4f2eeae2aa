"""Settings of the brachiation robot (``--set plant.KEY`` / ``task.KEY``), their MjSpec edits,
and its scenarios (paper 001, section V)."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from cablesim.disturbances import PlantDisturbances
from cablesim.protocol import Scenario
from cablesim.setting_fields import require, setting

THETA_JOINTS = ("theta1", "theta2", "theta3")
CATCH_RULE_KEYS = (
    "catch_line_tolerance",
    "catch_target_radius",
    "catch_min_advance",
    "catch_min_interval",
    "grasp_step",
)


@dataclass(frozen=True)
class BrachiationPlant(PlantDisturbances):
    """Perturbations of the simulated plant; the controller's model stays nominal."""

    arm_mass: float | None = setting(
        None, "mass of each arm of the plant (none: the MJCF's 1.2 kg)", "kg", 1e-3, 100.0
    )
    body_mass: float | None = setting(
        None, "body mass of the plant (none: the MJCF's 3 kg)", "kg", 1e-3, 100.0
    )
    friction: float | None = setting(
        None,
        "every viscous friction coefficient Fv of the plant (none: the MJCF's 0.05)",
        "N m s/rad",
        0.0,
        10.0,
    )
    torque_noise: float = setting(
        0.0, "std of white noise on the torque the motor delivers, per tick (seeded)", "N m", 0.0, 1e3
    )
    torque_response: float = setting(
        1.0,
        "motor response k per tick: level += k (command - level) (1: exact; below: lag; above: overshoot)",
        "",
        0.0,
        2.0,
        lo_open=True,
    )

    def actuator(self) -> tuple[float, float]:
        return self.torque_noise, self.torque_response


@dataclass(frozen=True)
class BrachiationTask:
    """Initial pose, target and catch rule of a brachiation run."""

    initial_theta: tuple[float, ...] = setting(
        (-3 * np.pi / 4, -np.pi / 2, np.pi / 4),
        "initial theta1..3 (hand 1 grasping)",
        "rad",
        -2 * np.pi,
        2 * np.pi,
    )
    grasp_step: float = setting(
        0.7, "target grasp point ahead of the fixed hand along the line", "m", 0.0, 1.0, lo_open=True
    )
    catch_line_tolerance: float = setting(
        0.02, "catch rule: free hand at most this far from the line", "m", 0.0, 0.5, lo_open=True
    )
    catch_target_radius: float | None = setting(
        None, "catch rule: and this close to the target point (none: off)", "m", 0.0, 1.0, lo_open=True
    )
    catch_min_advance: float = setting(
        0.3, "catch rule: free hand at least this far ahead of the fixed hand", "m", 0.0, 1.0
    )
    catch_min_interval: float = setting(
        0.5, "catch rule: at least this long since the last switch", "s", 0.0, 60.0
    )
    max_grasps: int = setting(1000, "stop switching after this many grasps", "", 0, 100000)

    def __post_init__(self):
        require(len(self.initial_theta) == 3, "initial_theta needs 3 angles")

    def catch_rule(self) -> dict:
        return {k: getattr(self, k) for k in CATCH_RULE_KEYS}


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
        name="brachiation-sim1",
        description="paper 001 section V, simulation 1: theta = (-3pi/4, -pi/2, pi/4), paper NMPC",
        robot="brachiation",
        duration=20.0,
        default_controller="nmpc",
        period=0.1,
        task=BrachiationTask(initial_theta=SIM1_THETA),
        plant=BrachiationPlant(),
        controller_overrides={"preset": "paper"},
    ),
    Scenario(
        name="brachiation-sim2",
        description="paper 001 section V, simulation 2: stretched, theta = (-pi, 0, pi/2), paper NMPC",
        robot="brachiation",
        duration=20.0,
        default_controller="nmpc",
        period=0.1,
        task=BrachiationTask(initial_theta=SIM2_THETA),
        plant=BrachiationPlant(),
        controller_overrides={"preset": "paper"},
    ),
    Scenario(
        name="brachiation-traverse",
        description=(
            "continuous brachiation for 60 s from the sim-1 pose, strict catch rule (5 cm), planned swings"
        ),
        robot="brachiation",
        duration=60.0,
        default_controller="swing-rti",
        period=0.02,
        task=BrachiationTask(initial_theta=SIM1_THETA, catch_target_radius=0.05),
        plant=BrachiationPlant(),
    ),
)
