"""Named, validated run descriptions, gathered from the installed robots, and ``prepare``,
which builds the plant, the robot adapter and the controller of a run."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from functools import cache
from typing import Any

import mujoco
import numpy as np

from cablesim.disturbances import DisturbanceDriver
from cablesim.errors import CablesimError, ControllerError, ScenarioError, SettingsError
from cablesim.model_files import compile_spec, load_spec
from cablesim.protocol import Controller, Robot, Scenario
from cablesim.registry import load_controller_class
from cablesim.robots import available_robots, load_robot
from cablesim.settings import apply_overrides, setting, split_assignments


@dataclass(frozen=True)
class RunSettings:
    """Loop settings (``--set run.KEY``)."""

    period: float = setting(
        0.01, "controller period, a whole multiple of the model timestep", "s", 0.0, 1.0, lo_open=True
    )


@cache
def all_scenarios() -> dict[str, Scenario]:
    """Every installed robot's scenarios, by name."""
    out: dict[str, Scenario] = {}
    for name in available_robots():
        for scenario in load_robot(name).scenarios:
            if scenario.name in out:
                raise ScenarioError(f"scenario '{scenario.name}' is defined twice")
            out[scenario.name] = scenario
    return out


def get_scenario(name: str) -> Scenario:
    scenarios = all_scenarios()
    if name not in scenarios:
        raise ScenarioError(f"unknown scenario '{name}'; choose one of: {', '.join(scenarios)}")
    return scenarios[name]


@dataclass
class PreparedRun:
    scenario: Scenario
    model: mujoco.MjModel
    data: mujoco.MjData
    robot: Robot
    controller: Controller
    controller_name: str
    controller_settings: Any
    plant: Any
    period: float
    duration: float
    seed: int

    def info(self) -> dict:
        return {
            "scenario": self.scenario.name,
            "robot": self.scenario.robot,
            "controller": self.controller_name,
            "controller_settings": asdict(self.controller_settings),
            "plant": asdict(self.plant),
            "task": asdict(self.robot.task),
            "period_s": self.period,
            "timestep_s": float(self.model.opt.timestep),
            "duration_s": self.duration,
            "seed": self.seed,
        }


@dataclass(frozen=True)
class ResolvedSettings:
    """Every settings section of a run, overrides applied and validated (nothing built yet)."""

    scenario: Scenario
    robot_cls: type
    controller_cls: type
    controller_name: str
    controller: Any
    plant: Any
    task: Any
    run: RunSettings

    def sections(self) -> dict[str, Any]:
        return {"controller": self.controller, "plant": self.plant, "task": self.task, "run": self.run}


def resolve(name: str, controller: str | None = None, sets: list[str] | None = None) -> ResolvedSettings:
    """The scenario's settings with ``--set`` overrides; the scenario's controller overrides
    apply only to its own default controller."""
    scenario = get_scenario(name)
    groups = split_assignments(sets or [])
    unknown = set(groups) - set(SECTIONS)
    if unknown:
        raise SettingsError(
            f"unknown --set section '{sorted(unknown)[0]}'; choose one of: {', '.join(SECTIONS)}"
        )
    robot_cls = load_robot(scenario.robot)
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
    overrides = dict(scenario.controller_overrides) if controller_name == scenario.default_controller else {}
    overrides.update(groups.get("controller", {}))
    settings = apply_overrides(cls.Settings(), overrides, "controller")
    return ResolvedSettings(scenario, robot_cls, cls, controller_name, settings, plant, task, run)


def compile_model(robot_cls, task, plant, seed: int = 0) -> mujoco.MjModel:
    """The robot's model with the task's MjSpec edits, and the plant's perturbations when
    ``plant`` is given (None: the nominal model the controller knows)."""
    spec = load_spec(robot_cls.model_path())
    robot_cls.edit_spec(spec, task, plant, np.random.default_rng(seed))
    return compile_spec(spec)


SECTIONS = ("controller", "plant", "task", "run")
MAX_DURATION_S = 3600.0


def prepare(
    name: str,
    controller: str | None = None,
    duration: float | None = None,
    sets: list[str] | None = None,
    seed: int = 0,
) -> PreparedRun:
    """Validate everything and build the plant, robot adapter and controller of a run."""
    if duration is not None and not (0 < duration <= MAX_DURATION_S):
        raise SettingsError(f"--duration must be in (0, {MAX_DURATION_S:g}] s")
    if not 0 <= seed < 2**32:
        raise SettingsError(f"--seed must be in [0, 2^32), got {seed}")
    r = resolve(name, controller, sets)
    period = r.run.period
    duration = r.scenario.duration if duration is None else duration
    if duration < period * (1 - 1e-9):
        raise SettingsError(f"--duration {duration:g} s is shorter than one control period ({period:g} s)")
    robot_cls = r.robot_cls
    nominal = compile_model(robot_cls, r.task, None, seed)
    model = compile_model(robot_cls, r.task, r.plant, seed)
    data = mujoco.MjData(model)
    sensor_seed, disturbance_seed = np.random.SeedSequence(seed).spawn(2)  # apart from the spec's stream
    robot = robot_cls(model, r.task, r.plant, nominal, np.random.default_rng(sensor_seed))
    robot.disturbances = DisturbanceDriver.create(
        model, robot, duration, np.random.default_rng(disturbance_seed)
    )
    try:
        ctrl = r.controller_cls(robot_cls.analytic_model(nominal), r.controller, period)
    except CablesimError:
        raise
    except Exception as exc:  # a plugin's own bug: one line, not a traceback
        raise ControllerError(
            f"controller '{r.controller_name}' failed to start: {type(exc).__name__}: {exc}"
        ) from exc
    return PreparedRun(
        r.scenario, model, data, robot, ctrl, r.controller_name, r.controller, r.plant, period, duration, seed
    )
