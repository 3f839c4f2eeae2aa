"""The small interfaces of cablesim: Controller, Robot (in parts), Sink, and what flows between
them. Data flows one way: a :class:`Robot` turns ``MjData`` into an observation, a
:class:`Controller` the observation into a :class:`StepResult`, the robot applies its command and
writes one trace row per tick, each :class:`Sink` reads the ticks; metrics are a pure function of
the trace arrays (:meth:`Robot.metrics`)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

from cablesim.display import Display, Marker, OverlayLine, Panel, Series
from cablesim.errors import ScenarioError

__all__ = [  # the display's parts live in cablesim.display; named here too, where robots import them
    "Analyses", "Analysis", "AnalysisReport", "Controller", "Display", "Marker", "OverlayLine", "Panel",
    "PlantBinding", "Record", "Robot", "RobotBase", "RobustnessLevels", "Scenario", "Series", "Sink",
    "Status", "StepResult", "View",
]  # fmt: skip


class Status(StrEnum):
    """What a controller tick achieved; the solver's own words go into ``StepResult.detail``."""

    OK = "ok"  # solved as posed
    SOFTENED = "softened"  # solved a relaxed problem (e.g. hard terminal -> soft terminal)
    CLIPPED = "clipped"  # the command was clipped to its bounds
    UNCONVERGED = "unconverged"  # the solver stopped short; its iterate was used
    FALLBACK = "fallback"  # the solve failed; an earlier plan or a safe command was used
    FAILED = "failed"  # the solve failed and nothing better was at hand
    STRANDED = "stranded"  # nowhere left to go short of the task's goal (the detail says where)

    @property
    def is_failure(self) -> bool:
        return self in (Status.FALLBACK, Status.FAILED, Status.UNCONVERGED)


@dataclass
class StepResult:
    """What one controller tick returns.

    ``prediction`` is the controller's predicted trajectory (rows = stages), in the coordinates
    the robot's :meth:`Robot.prediction_points` understands.
    """

    command: Any  # the robot's command: an array (tensions, a torque) or its typed value
    cost: float = float("nan")
    status: Status = Status.OK
    detail: str = ""
    solver_iterations: int = 0
    solver_time_s: float = float("nan")  # the solver's own time, as it reports it
    prediction: np.ndarray | None = None
    extra: dict[str, float] = field(default_factory=dict)
    waited_s: float = 0.0  # wall time the tick only waited for a worker: not compute (cablesim/compute.py)

    @property
    def failed(self) -> bool:
        return self.status.is_failure


class Controller(Protocol):
    """Controller plugin interface (entry-point group ``cablesim.controllers``).

    Class attributes: ``robot`` (the registered name of the robot it drives) and ``Settings``
    (a dataclass of its settings, each reachable as ``--set controller.KEY``); optionally
    ``compensates``, the disturbances it compensates (``"delay"``, ``"actuator_response"``) and
    the setting of its own each is set to (the robustness battery's compensated cases). Constructor:
    ``Controller(model, settings, period)`` where ``model`` is the robot's analytic model.
    """

    robot: ClassVar[str]
    Settings: ClassVar[type]

    def __init__(self, model: Any, settings: Any, period: float) -> None: ...

    def reset(self, observation: Any) -> None: ...

    def step(self, observation: Any) -> StepResult: ...


@dataclass(frozen=True, kw_only=True)
class Scenario:
    """A named run: robot, task and plant settings, duration, controller and its overrides.

    ``controller_overrides`` apply only when the scenario's own ``default_controller`` runs.
    """

    name: str
    description: str
    robot: str
    duration: float
    default_controller: str
    period: float
    task: Any
    plant: Any
    controller_overrides: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class RobustnessLevels:
    """A robot's robustness battery (``cablesim robustness``; cablesim/sweeps/robustness.py):
    the controllers it scores by default, the run length, the nominal value of each model
    parameter to mismatch, the levels of sensor noise, pushes and the actuators' noise and
    response (with the robot's names of those settings), extra cases by
    ``"category: case"`` label, and the robot's own curves for ``--levels``."""

    controllers: tuple[str, ...]
    duration: float
    model_parameters: Mapping[str, float | tuple[float, ...]]
    sensor_noise: tuple[float, ...]
    push_force: tuple[float, ...]
    push_duration: float
    push_interval: float
    actuator_noise: tuple[str, tuple[float, ...]] = ("", ())  # (setting, levels)
    actuator_response: tuple[str, tuple[float, ...]] = ("", ())  # (setting, levels of k)
    extra: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    # the robot's own curves (--levels): category -> (low, high, cases(k, level) -> [(label, sets)], unit)
    curves: Mapping[str, tuple[float, float, Callable[[int, float], list], str]] = field(default_factory=dict)


@dataclass(frozen=True)
class AnalysisReport:
    """What a robot's analysis returns: its figures and data as a dict (also what it wrote to
    its output folder) and the labelled lines ``cablesim`` prints."""

    data: dict
    lines: tuple[tuple[str, str], ...]


class PlantBinding(Protocol):
    """The robot on the MuJoCo plant: reset, observe, apply, and the hooks around physics.

    ``per_physics_step`` True asks the loop to call ``before_physics_step(data)`` before every
    physics step (a winch's drive) and ``after_physics_step(data)`` after it (a grasp
    supervisor), returning its events; False lets the loop step the physics in bulk.
    ``tick_events()`` gives the events of the tick just applied (a cable
    failure). ``plant`` is the plant settings the run perturbs; ``push_body`` / ``push_axes``
    name the body and the world axes of ``plant.push_*`` pulses (None: the robot cannot be
    pushed)."""

    plant: Any
    per_physics_step: bool
    push_body: ClassVar[str | None]
    push_axes: ClassVar[tuple[int, ...]]

    def reset(self, data: Any) -> None: ...

    def observe(self, data: Any) -> Any: ...

    def check_run(self, duration: float) -> list[str]:
        """Before the run: refuse (SettingsError, one line) what the robot cannot do over
        ``duration``; return warning lines for what it can, but should be told of."""
        ...

    def apply(self, data: Any, command: np.ndarray) -> np.ndarray: ...

    def before_physics_step(self, data: Any) -> None: ...

    def after_physics_step(self, data: Any) -> list[dict]: ...

    def tick_events(self) -> list[dict]: ...


class Record(Protocol):
    """What a run of the robot records and concludes: its trace columns (``trace_schema``:
    column -> meaning and unit), one row per tick, per-run constants, metrics as a pure
    function of the trace, health from the metrics, and which metrics the run summary
    (``summary_keys``) and a sweep's summary figures (``sweep_metrics``) show;
    ``wall_clock_metrics`` are its metrics that measure wall time (they differ between two runs
    of the same settings)."""

    trace_schema: ClassVar[Mapping[str, str]]
    summary_keys: ClassVar[tuple[str, ...]]
    sweep_metrics: ClassVar[tuple[str, ...]]
    wall_clock_metrics: ClassVar[tuple[str, ...]]

    def trace_row(self, data: Any, observation: Any) -> dict[str, np.ndarray]: ...

    def constants(self) -> dict[str, np.ndarray]:
        """Per-run constants written once into the trace (bounds, rules) for the metrics."""
        ...

    @classmethod
    def metrics(cls, trace: Mapping[str, np.ndarray]) -> dict: ...

    @classmethod
    def health(cls, metrics: dict) -> list[tuple[str, str]]:
        """``(level, reason)`` pairs, level "degraded" or "failed": the robot's own criteria of a
        run gone wrong, read from its metrics (docs/reliability.md, "Run health")."""
        ...


class View(Protocol):
    """How the sinks show the robot: the display (rerun panels, markers, cameras, overlay), a
    controller's prediction as world points, fixed paths, and the run's figures (and any named
    sets of figures besides, ``figure_sets``)."""

    display: Display
    figure_sets: ClassVar[Mapping[str, str]]

    def prediction_points(self, observation: Any, prediction: np.ndarray) -> np.ndarray:
        """A controller's prediction as world points (n, 3) to draw."""
        ...

    def static_paths(self, duration: float) -> dict[str, np.ndarray]:
        """Fixed world polylines to draw once (e.g. the reference path), by rerun path."""
        ...

    @classmethod
    def figures(cls, trace: Mapping[str, np.ndarray], metrics: dict, out: Path) -> list[Path]: ...

    @classmethod
    def figure_set(cls, name: str, trace: Mapping[str, np.ndarray], metrics: dict, out: Path) -> list[Path]:
        """The run drawn as the named set of ``figure_sets`` (``cablesim plot --figures NAME``;
        ``figure_sets`` maps each name to what it draws)."""
        ...


class Analysis(Protocol):
    """A robot's own command ``cablesim NAME [SCENARIO] [--set task.KEY=VALUE] ...`` and API
    function ``cablesim.analyze(NAME, SCENARIO, **options)`` (``cablesim.NAME``, dashes as
    underscores), whose options the core does not know: ``add_arguments`` adds them to its
    parser, ``options`` makes them ``run``'s keyword arguments, ``run`` computes it on the
    scenario's task and its nominal model, writes what it writes and returns its report. An
    analysis whose ``scenario_argument`` is False takes no SCENARIO and no ``--set`` (its own
    positionals instead): it runs on the first scenario of its robot."""

    name: str
    help: str

    @property
    def run(self) -> Callable[..., AnalysisReport]: ...  # run(scenario, task, model, **its options)

    def add_arguments(self, parser: Any) -> None: ...

    def options(self, args: Any) -> dict[str, Any]: ...


class Analyses(Protocol):
    """The robot's own commands (:class:`Analysis`) and its robustness battery's levels (None:
    none) and success criterion on a sweep row (its docstring is the criterion's text)."""

    analyses: ClassVar[tuple[Analysis, ...]]
    robustness: ClassVar[RobustnessLevels | None]

    @staticmethod
    def robustness_success(row: dict) -> bool: ...


class Robot(PlantBinding, Record, View, Analyses, Protocol):
    """Robot plugin interface (entry-point group ``cablesim.robots``), in its parts above.

    A robot owns its model file, its ``Plant`` and ``Task`` settings dataclasses (``--set
    plant.KEY`` / ``task.KEY``), the MjSpec edits they make, its analytic model and its
    scenarios. Subclass :class:`RobotBase` for the defaults of every optional hook.

    Constructor: ``Robot(model, task, plant=None, nominal=None, rng=None)``: ``model`` is the
    plant's compiled model, ``nominal`` the one the controller knows (the task's edits without
    the plant's perturbations: what a real robot's estimator would know), ``rng`` the run's
    seeded generator for the robot's sensor faults.
    """

    name: ClassVar[str]
    Plant: ClassVar[type]
    Task: ClassVar[type]
    scenarios: ClassVar[tuple[Scenario, ...]]
    gym_tasks: ClassVar[Mapping[str, str]]  # Gymnasium id -> "module:Class" (cablesim.envs)
    task: Any

    def __init__(
        self,
        model: Any,
        task: Any,
        plant: Any = None,
        nominal: Any = None,
        rng: np.random.Generator | None = None,
    ) -> None: ...

    @classmethod
    def model_spec(cls, task: Any = None, plant: Any = None) -> Any:
        """The MjSpec of ``task`` and ``plant`` (None: the robot's default model), before any
        edit: a task may pick one of the robot's shipped variants, a plant the robot itself (a
        cable robot's description). :class:`RobotBase` loads :meth:`model_path`'s file."""
        ...

    @classmethod
    def edit_spec(cls, spec: Any, task: Any, plant: Any | None, rng: np.random.Generator) -> None:
        """Edit the MjSpec: the task's edits always, the plant's perturbations when given."""
        ...

    @classmethod
    def analytic_model(cls, model: Any) -> Any: ...


class RobotBase:
    """The defaults of every optional hook of :class:`Robot`: no per-step hook, no run check, no
    tick events, nothing to push, no constants, paths or health criteria, no extra summary
    lines, no analyses, no figure sets besides the run's and no robustness battery."""

    name: ClassVar[str]
    gym_tasks: ClassVar[Mapping[str, str]] = {}
    plant: Any = None
    per_physics_step: bool = False
    push_body: ClassVar[str | None] = None
    push_axes: ClassVar[tuple[int, ...]] = (0, 1, 2)
    summary_keys: ClassVar[tuple[str, ...]] = ()
    sweep_metrics: ClassVar[tuple[str, ...]] = ()
    wall_clock_metrics: ClassVar[tuple[str, ...]] = ()
    analyses: ClassVar[tuple[Analysis, ...]] = ()
    figure_sets: ClassVar[Mapping[str, str]] = {}
    robustness: ClassVar[RobustnessLevels | None] = None

    @classmethod
    def model_path(cls, task: Any = None) -> Path:
        """The MJCF file of ``task`` (a robot whose model is a file overrides this)."""
        raise ScenarioError(f"the {cls.name} robot has no model file; use model_spec")

    @classmethod
    def model_spec(cls, task: Any = None, plant: Any = None) -> Any:
        from cablesim.model_files import load_spec

        return load_spec(cls.model_path(task))

    @classmethod
    def model_source(cls, task: Any = None, plant: Any = None) -> Path:
        """The file :meth:`model_spec` reads (an MJCF, or a description it is generated from)."""
        return cls.model_path(task)

    def before_physics_step(self, data: Any) -> None:
        return None

    def after_physics_step(self, data: Any) -> list[dict]:
        return []

    def tick_events(self) -> list[dict]:
        return []

    def constants(self) -> dict[str, np.ndarray]:
        return {}

    def static_paths(self, duration: float) -> dict[str, np.ndarray]:
        return {}

    def check_run(self, duration: float) -> list[str]:
        return []

    @classmethod
    def health(cls, metrics: dict) -> list[tuple[str, str]]:
        return []

    @staticmethod
    def robustness_success(row: dict) -> bool:
        """the run's health is ok."""
        return row.get("health") == "ok"

    @classmethod
    def figure_set(cls, name, trace, metrics, out) -> list[Path]:
        raise ScenarioError(f"the {cls.name} robot has no figure set {name!r}")


class Sink(Protocol):
    """Reads a run tick by tick. ``on_physics_step(data)`` is optional (a video's frames).

    A tick's ``events`` list is complete once that tick's physics interval has run: read it at
    the next tick or at ``close``.
    """

    def open(self, model: Any, data: Any, robot: Robot, n_ticks: int, period: float) -> None: ...

    def on_tick(self, tick: Any, data: Any) -> None: ...

    def close(self, outcome: Any) -> None: ...
