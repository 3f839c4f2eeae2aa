"""Named, validated run descriptions: model + plant overrides + task + duration + controller."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import mujoco
import numpy as np

from cablesim.errors import ControllerError, ScenarioError, SettingsError
from cablesim.model_files import compile_spec, load_spec
from cablesim.registry import load_controller_class
from cablesim.robots import brachiation, cable
from cablesim.robots.brachiation_dynamics import BrachiationModel
from cablesim.robots.cable_dynamics import CableRobotDynamics
from cablesim.settings import apply_overrides, require, split_assignments

ROBOTS = {"cable": cable.CableRobot, "brachiation": brachiation.BrachiationRobot}
PLANT_EDITS = {"cable": cable.apply_plant, "brachiation": brachiation.apply_plant}
TASK_EDITS = {"cable": cable.apply_task, "brachiation": brachiation.apply_task}


@dataclass(frozen=True)
class RunSettings:
    period: float  # controller period (s), a whole multiple of the model timestep

    def __post_init__(self):
        require(0 < self.period <= 1.0, "period must be in (0, 1] s")


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    robot: str
    duration: float
    default_controller: str
    period: float
    task: object
    plant: object
    controller_overrides: dict[str, str] = field(default_factory=dict)


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "cable-seed",
            "paper 000 section 6: X0 -> sinusoid/cubic reference, umax = 100 N, 5 s",
            "cable", 5.0, "iol-lmpc", 0.01, cable.CableTask(), cable.CablePlant(),
        ),
        Scenario(
            "cable-seed-tight",
            "cable-seed with umax = 50 N: the upper tension bound binds near t = 4.5 s",
            "cable", 5.0, "iol-lmpc", 0.01, cable.CableTask(umax=50.0), cable.CablePlant(),
        ),
        Scenario(
            "brachiation-sim1",
            "paper 001 section V, simulation 1: theta = (-3pi/4, -pi/2, pi/4), paper NMPC",
            "brachiation", 20.0, "nmpc", 0.1,
            brachiation.BrachiationTask(initial_theta=(-3 * np.pi / 4, -np.pi / 2, np.pi / 4)),
            brachiation.BrachiationPlant(),
            controller_overrides={"preset": "paper"},
        ),
        Scenario(
            "brachiation-sim2",
            "paper 001 section V, simulation 2: stretched, theta = (-pi, 0, pi/2), paper NMPC",
            "brachiation", 20.0, "nmpc", 0.1,
            brachiation.BrachiationTask(initial_theta=(-np.pi, 0.0, np.pi / 2)),
            brachiation.BrachiationPlant(),
            controller_overrides={"preset": "paper"},
        ),
        Scenario(
            "brachiation-traverse",
            "continuous brachiation for 60 s from the sim-1 pose, strict catch rule (5 cm)",
            "brachiation", 60.0, "nmpc", 0.02,
            brachiation.BrachiationTask(initial_theta=(-3 * np.pi / 4, -np.pi / 2, np.pi / 4),
                                        catch_target_radius=0.05),
            brachiation.BrachiationPlant(),
        ),
    )
}


def register(scenario: Scenario) -> None:
    SCENARIOS[scenario.name] = scenario


def get_scenario(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise ScenarioError(f"unknown scenario '{name}'; choose one of: {', '.join(SCENARIOS)}")
    return SCENARIOS[name]


def analytic_model(robot: str, model: mujoco.MjModel):
    """The controller's model, read from a (nominal) compiled model."""
    if robot == "cable":
        return CableRobotDynamics.from_model(model)
    return BrachiationModel.from_model(model)


@dataclass
class PreparedRun:
    scenario: Scenario
    model: mujoco.MjModel
    data: mujoco.MjData
    robot: object
    controller: object
    controller_name: str
    controller_settings: object
    plant: object
    period: float
    duration: float
    seed: int

    def info(self) -> dict:
        return {
            "scenario": self.scenario.name,
            "controller": self.controller_name,
            "controller_settings": asdict(self.controller_settings),
            "plant": asdict(self.plant),
            "task": asdict(self.robot.task),
            "period_s": self.period,
            "timestep_s": float(self.model.opt.timestep),
            "duration_s": self.duration,
            "seed": self.seed,
        }


def prepare(
    name: str,
    controller: str | None = None,
    duration: float | None = None,
    sets: list[str] | None = None,
    seed: int = 0,
) -> PreparedRun:
    """Validate everything and build the plant, robot adapter and controller of a run."""
    scenario = get_scenario(name)
    if duration is not None and not (0 < duration <= 3600):
        raise SettingsError("--duration must be in (0, 3600] s")
    groups = split_assignments(sets or [])
    unknown = set(groups) - {"controller", "plant", "task", "run"}
    if unknown:
        raise SettingsError(
            f"unknown --set section '{sorted(unknown)[0]}'; choose one of: controller, plant, task, run"
        )
    robot_cls = ROBOTS[scenario.robot]
    task = apply_overrides(scenario.task, groups.get("task", {}), "task")
    plant = apply_overrides(scenario.plant, groups.get("plant", {}), "plant")
    run = apply_overrides(RunSettings(scenario.period), groups.get("run", {}), "run")

    controller_name = controller or scenario.default_controller
    cls = load_controller_class(controller_name)
    if getattr(cls, "robot", None) != scenario.robot:
        raise ControllerError(
            f"controller '{controller_name}' drives the {getattr(cls, 'robot', '?')} robot, "
            f"not the {scenario.robot} robot of scenario '{name}'"
        )
    overrides = dict(scenario.controller_overrides)
    overrides.update(groups.get("controller", {}))
    settings = apply_overrides(cls.Settings(), overrides, "controller")

    nominal_spec = load_spec(robot_cls.model_name)
    TASK_EDITS[scenario.robot](nominal_spec, task)
    nominal = compile_spec(nominal_spec)
    spec = load_spec(robot_cls.model_name)
    TASK_EDITS[scenario.robot](spec, task)
    PLANT_EDITS[scenario.robot](spec, plant, np.random.default_rng(seed))
    model = compile_spec(spec)
    data = mujoco.MjData(model)
    robot = robot_cls(model, task)
    ctrl = cls(analytic_model(scenario.robot, nominal), settings, run.period)
    return PreparedRun(scenario, model, data, robot, ctrl, controller_name, settings, plant,
                       run.period, duration or scenario.duration, seed)
