"""Named, validated run descriptions, gathered from the installed robots, and ``prepare``,
which builds the plant, the robot adapter and the controller of a run."""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass
from typing import Any

import mujoco
import numpy as np

from cablesim import interrupt
from cablesim.disturbances import DisturbanceDriver
from cablesim.errors import CablesimError, ControllerError, RunInterrupted, ScenarioError, SettingsError
from cablesim.loop import RunOutcome, bind_compute, simulate
from cablesim.model_files import compile_spec
from cablesim.protocol import Controller, Robot, Scenario
from cablesim.registry import load_controller_class
from cablesim.robots import all_scenarios, load_robot
from cablesim.setting_fields import apply_overrides, setting, split_assignments


@dataclass(frozen=True)
class RunSettings:
    """Loop settings (``--set run.KEY``)."""

    period: float = setting(
        0.01, "controller period, a whole multiple of the model timestep", "s", 0.0, 1.0, lo_open=True
    )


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
    disturbances: DisturbanceDriver | None = None  # the plant's delay and pushes
    model_xml: str = ""  # the plant's compiled MJCF (task edits and perturbations applied)
    settings: ResolvedSettings | None = None  # every settings section, resolved

    def simulate(self, sinks: list) -> RunOutcome:
        """The run in the loop, with these sinks."""
        return simulate(
            self.model, self.data, self.robot, self.controller, self.period, self.duration, sinks,
            self.disturbances,
        )  # fmt: skip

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
    robot_cls: type[Robot]
    controller_cls: type[Controller]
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


def compile_model_xml(
    robot_cls, task, plant, seed: int = 0, perturb: bool = True
) -> tuple[mujoco.MjModel, str]:
    """The robot's model (``plant`` may choose the robot) with the task's MjSpec edits, and the
    plant's perturbations when ``perturb`` and ``plant`` is given (else the nominal model the
    controller knows); with its MJCF."""
    spec = robot_cls.model_spec(task, plant)
    robot_cls.edit_spec(spec, task, plant if perturb else None, np.random.default_rng(seed))
    model = compile_spec(spec)
    return model, spec.to_xml()


def compile_model(robot_cls, task, plant, seed: int = 0, perturb: bool = True) -> mujoco.MjModel:
    """:func:`compile_model_xml` without the MJCF."""
    return compile_model_xml(robot_cls, task, plant, seed, perturb)[0]


SECTIONS = ("controller", "plant", "task", "run")
MAX_DURATION_S = 3600.0


@dataclass
class Plant:
    """The plant of a run, built: its compiled model and data, the robot adapter, the nominal
    model the controller knows, the disturbances, the resolved settings."""

    settings: ResolvedSettings
    model: mujoco.MjModel
    model_xml: str
    nominal: mujoco.MjModel
    data: mujoco.MjData
    robot: Robot
    disturbances: DisturbanceDriver | None
    period: float
    duration: float
    seed: int


def build_plant(r: ResolvedSettings, duration: float | None = None, seed: int = 0) -> Plant:
    """The plant of resolved settings (duration None: the scenario's), validated."""
    if duration is not None and not (0 < duration <= MAX_DURATION_S):
        raise SettingsError(f"--duration must be in (0, {MAX_DURATION_S:g}] s")
    if not 0 <= seed < 2**32:
        raise SettingsError(f"--seed must be in [0, 2^32), got {seed}")
    period = r.run.period
    duration = r.scenario.duration if duration is None else duration
    if duration < period * (1 - 1e-9):
        raise SettingsError(f"--duration {duration:g} s is shorter than one control period ({period:g} s)")
    robot_cls = r.robot_cls
    nominal = compile_model(robot_cls, r.task, r.plant, seed, perturb=False)
    model, model_xml = compile_model_xml(robot_cls, r.task, r.plant, seed)
    data = mujoco.MjData(model)
    sensor_seed, disturbance_seed = np.random.SeedSequence(seed).spawn(2)  # apart from the spec's stream
    robot = robot_cls(model, r.task, r.plant, nominal, np.random.default_rng(sensor_seed))
    for line in robot.check_run(duration):
        print(f"cablesim: warning: {line}", file=sys.stderr)
    disturbances = DisturbanceDriver.create(model, robot, duration, np.random.default_rng(disturbance_seed))
    return Plant(r, model, model_xml, nominal, data, robot, disturbances, period, duration, seed)


def build_controller(plant: Plant) -> Controller:
    """The resolved controller on the plant's nominal model, warmed up (:func:`warm_up`)."""
    r = plant.settings
    try:
        ctrl = r.controller_cls(r.robot_cls.analytic_model(plant.nominal), r.controller, plant.period)
    except CablesimError:
        raise
    except Exception as exc:  # a plugin's own bug: one line, not a traceback
        raise ControllerError(
            f"controller '{r.controller_name}' failed to start: {type(exc).__name__}: {exc}"
        ) from exc
    bind_compute(ctrl, plant.disturbances)  # before the warm-up: a worker it needs starts there
    warm_up(r.robot_cls, plant.model, r.task, r.plant, plant.nominal, ctrl)
    return ctrl


def prepare(
    name: str,
    controller: str | None = None,
    duration: float | None = None,
    sets: list[str] | None = None,
    seed: int = 0,
) -> PreparedRun:
    """Validate everything and build the plant, robot adapter and controller of a run."""
    r = resolve(name, controller, sets)
    plant = build_plant(r, duration, seed)
    return PreparedRun(
        scenario=r.scenario,
        model=plant.model,
        data=plant.data,
        robot=plant.robot,
        controller=build_controller(plant),
        controller_name=r.controller_name,
        controller_settings=r.controller,
        plant=r.plant,
        period=plant.period,
        duration=plant.duration,
        seed=seed,
        disturbances=plant.disturbances,
        model_xml=plant.model_xml,
        settings=r,
    )


WARM_TICKS = 10  # the warm-up's ticks (Python adapts a function after its first ~8 calls)


def warm_up(robot_cls, model: mujoco.MjModel, task, plant, nominal: mujoco.MjModel, controller) -> None:
    """``WARM_TICKS`` ticks of the controller before the run's clock starts, on the initial
    observation of a scratch robot (its own data and noise stream: the run's are untouched), so
    that lazy imports, solver set-up and first-call costs are paid here and not by the first
    timed tick. Several, because Python's specializing interpreter adapts a function's bytecode
    only after its first few calls: with one, a fast controller's first timed tick ran 2-4x its
    later ones. A fixed number, so that a controller whose reset keeps something of its ticks
    is warmed the same way in every run. The loop resets the controller before the run. A
    warm-up tick that fails is left to the run's own first tick, which reports it with the trace
    kept; a controller that finds its settings do not fit the scenario (SettingsError, e.g. an
    obstacle where its first grasp must go) stops the run here, before it starts, as bad input."""
    scratch = mujoco.MjData(model)
    robot = robot_cls(model, task, plant, nominal, np.random.default_rng(0))
    robot.reset(scratch)
    observation = robot.observe(scratch)
    try:
        controller.reset(observation)
        for _ in range(WARM_TICKS):
            if interrupt.requested() is not None:  # a stop request: no more warming
                break
            controller.step(observation)
    except SettingsError:
        raise
    except RunInterrupted:
        return
    except Exception:  # noqa: BLE001 - reported by the run's first tick instead
        pass
