"""The Python API: everything the ``cablesim`` commands do, as functions that return objects.

Each function raises the typed exceptions of :mod:`cablesim.errors` for bad input, before
anything runs; a run that fails midway (a diverged simulation, a controller's error, an
interrupt) is still a :class:`Run`, with its trace so far and the failure in ``Run.error``
(``Run.check()`` raises it). Nothing is written unless an ``out`` folder is given.

    import cablesim
    r = cablesim.run("cable-seed", duration=2, settings={"plant.mass": 12})
    print(r.metrics["position_rms_settled_m"], r.trace["t"].shape)
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cablesim import interrupt
from cablesim.errors import CablesimError, ScenarioError, SettingsError
from cablesim.protocol import Analysis, AnalysisReport, Robot, Scenario, Sink

if TYPE_CHECKING:  # cablesim.runs loads the loop and MuJoCo, not needed to name the scenarios
    from cablesim.runs import PreparedRun

Place = Callable[[Path], Path]
SinkFactory = Callable[["PreparedRun", Place], Sink | None]


def assignments(settings: Mapping[str, Any] | None) -> list[str]:
    """``{"section.key": value}`` as ``--set`` assignments; a tuple or list becomes a comma
    list, a bool ``true``/``false``."""
    out = []
    for key, value in (settings or {}).items():
        if not isinstance(key, str) or "." not in key:
            raise SettingsError(f"a setting is named 'section.key', got {key!r}")
        if isinstance(value, bool):
            value = "true" if value else "false"
        elif isinstance(value, list | tuple):
            value = ",".join(str(v) for v in value)
        out.append(f"{key}={value}")
    return out


def flat_settings(info: Mapping[str, Any]) -> dict[str, Any]:
    """A run's resolved settings as ``{"section.key": value}`` from its description."""
    out: dict[str, Any] = {}
    for section, key in (("controller", "controller_settings"), ("plant", "plant"), ("task", "task")):
        for name, value in (info.get(key) or {}).items():
            out[f"{section}.{name}"] = value
    if "period_s" in info:
        out["run.period"] = info["period_s"]
    return out


@dataclass
class Run:
    """A run: its metrics (``metrics.json``), its trace (named arrays, the names of
    ``trace.npz``), its resolved settings and, when it was written, its folder."""

    metrics: dict
    trace: dict[str, np.ndarray]
    settings: dict[str, Any]
    folder: Path | None = None
    figures: list[Path] = field(default_factory=list)
    error: CablesimError | None = None

    @property
    def health(self) -> dict:
        """``{"status": ok | degraded | failed, "reasons": [...]}``."""
        return self.metrics["health"]

    @property
    def info(self) -> dict:
        """The run's description and outcome (scenario, robot, controller, seed, ...)."""
        return json.loads(str(self.trace["run_json"]))

    def check(self) -> Run:
        """Raise the failure that stopped the run midway, if any; else return the run."""
        if self.error is not None:
            raise self.error
        return self


def scenarios() -> dict[str, Scenario]:
    """Every installed scenario, by name."""
    from cablesim.robots import all_scenarios

    return dict(all_scenarios())


def controllers() -> dict[str, str]:
    """Every installed controller and the robot it drives (an error text when it cannot load)."""
    from cablesim.registry import available_controllers, controller_robot

    out = {}
    for name in sorted(available_controllers()):
        try:
            out[name] = controller_robot(name)
        except CablesimError as exc:
            out[name] = f"unavailable: {exc}"
    return out


def settings(scenario: str, controller: str | None = None, sets: Mapping[str, Any] | None = None) -> dict:
    """Every ``section.key`` setting of a run: ``{"scenario", "robot", "controller", "rows"}``
    with one row per setting (``section``, ``key``, ``value``, ``unit``, ``allowed``,
    ``meaning``), as ``cablesim settings`` lists them."""
    from cablesim.runs import resolve
    from cablesim.setting_fields import describe

    r = resolve(scenario, controller, assignments(sets))
    rows = [
        {"section": section, **row} for section, obj in r.sections().items() for row in describe(obj, section)
    ]
    return {
        "scenario": r.scenario.name,
        "robot": r.scenario.robot,
        "controller": r.controller_name,
        "rows": rows,
    }


def prepare(
    scenario: str,
    *,
    controller: str | None = None,
    duration: float | None = None,
    settings: Mapping[str, Any] | None = None,
    seed: int = 0,
) -> PreparedRun:
    """The plant, robot and controller of a run, built and warmed up, not yet run. A Ctrl+C
    while it builds (swing plans, a warm-up solve) is held until it is done, so no solver is
    left half-way; then it raises KeyboardInterrupt, unless a caller's own signal handling
    (``cablesim run``) takes the request to the run."""
    from cablesim.runs import prepare as prepare_run

    with interrupt.handle_signals():
        prepared = prepare_run(scenario, controller, duration, assignments(settings), seed)
        if interrupt.requested() is not None and not interrupt.nested():
            raise KeyboardInterrupt
    return prepared


def run(
    scenario: str | PreparedRun,
    *,
    controller: str | None = None,
    duration: float | None = None,
    settings: Mapping[str, Any] | None = None,
    seed: int = 0,
    out: str | Path | None = None,
    sinks: Iterable[Sink | SinkFactory] = (),
    progress: bool = False,
    figures: bool = False,
    force: bool = False,
) -> Run:
    """Run a scenario (a name, or a run from :func:`prepare`) headless and return it.

    ``settings`` maps ``"section.key"`` to a value (``cablesim settings SCENARIO`` lists them).
    With ``out`` the run folder gets ``trace.npz``, ``metrics.json``, ``model.xml`` (the
    compiled MJCF it ran) and, with ``figures``, the figures; a failed run never replaces a good
    one there (it goes to ``OUT.failed``) unless ``force``. ``sinks`` are extra sinks (rerun,
    video), each a sink or a function ``(prepared_run, place) -> sink | None`` where ``place``
    maps an output path inside ``out`` to the staging folder that becomes ``out``."""
    from cablesim.outputs import RunFolder
    from cablesim.runs import PreparedRun
    from cablesim.sinks.progress import ProgressSink
    from cablesim.sinks.trace import TraceSink

    if isinstance(scenario, PreparedRun):
        if controller is not None or duration is not None or settings or seed:
            raise SettingsError("a prepared run takes no controller, duration, settings or seed")
        prepared = scenario
    else:
        prepared = prepare(scenario, controller=controller, duration=duration, settings=settings, seed=seed)
    folder = RunFolder(Path(out), force=force) if out is not None else None
    place: Place = folder.place if folder is not None else Path
    trace = TraceSink(folder.staging if folder else None, prepared.info(), prepared.model_xml)
    extra = [s if hasattr(s, "on_tick") else s(prepared, place) for s in sinks]
    run_sinks = [trace, *(s for s in extra if s is not None)]
    if progress:
        run_sinks.append(ProgressSink())
    written: list[Path] = []
    where = None
    try:
        with interrupt.handle_signals():
            outcome = prepared.simulate(run_sinks)
            if figures and folder is not None:
                written = _figures(folder.staging, outcome.ticks)
            if folder is not None:
                good = outcome.error is None and trace.metrics["health"]["status"] != "failed"
                where = folder.commit(good=good)
    finally:
        if folder is not None and folder.staging.exists():
            folder.discard()
    return Run(
        metrics=trace.metrics,
        trace=trace.arrays,
        settings=flat_settings(prepared.info()),
        folder=where,
        figures=[where / "figures" / p.name for p in written] if where else [],
        error=outcome.error,
    )


def _figures(folder: Path, ticks: int) -> list[Path]:
    if ticks < 2:
        print(f"cablesim: warning: no figures: the run has {ticks} tick(s), fewer than two", file=sys.stderr)
        return []
    from cablesim.figures import write_figures

    return write_figures(folder)


def load_run(path: str | Path) -> Run:
    """A run folder (``trace.npz`` + ``metrics.json``) read back."""
    from cablesim.figures import load_run as read

    trace, metrics = read(path)
    info = json.loads(str(trace["run_json"]))
    folder = Path(path)
    figures = sorted((folder / "figures").glob("*.png")) if (folder / "figures").is_dir() else []
    return Run(metrics=metrics, trace=trace, settings=flat_settings(info), folder=folder, figures=figures)


def plot(path: str | Path, out: str | Path | None = None, figure_set: str | None = None) -> list[Path]:
    """The figures of a run folder as PNGs (in ``out``, default ``PATH/figures``); with
    ``figure_set``, one of the robot's named sets instead (the brachiation robot's ``paper``:
    paper 001's Figs. 3-9)."""
    from cablesim.figures import write_figures
    from cablesim.outputs import check_dir

    if out is not None:
        check_dir(Path(out), "--out")
    return write_figures(path, out, figure_set)


@dataclass
class SweepResult:
    """A sweep's summary (``sweep.json``), its rows (one per run, ``results.csv``) and figures."""

    summary: dict
    rows: list[dict]
    figures: list[Path]


def sweep(
    scenario: str,
    *,
    vary: Mapping[str, str | Sequence[Any]],
    out: str | Path,
    controller: str | None = None,
    duration: float | None = None,
    settings: Mapping[str, Any] | None = None,
    seeds: int = 1,
    samples: int | None = None,
    keep_traces: bool = False,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
) -> SweepResult:
    """Every case of the ``vary`` grid (``{"plant.mass": "8:12:5"}``, or a list of values) times
    seeds 0..``seeds``-1, one row per run, resumable in ``out`` (docs/sweeps.md)."""
    from cablesim.outputs import check_dir
    from cablesim.robots import load_robot
    from cablesim.runs import get_scenario
    from cablesim.sweeps.figures import summary_figures
    from cablesim.sweeps.specs import parse_vary
    from cablesim.sweeps.sweep import SweepPlan, run_sweep

    if not vary:
        raise SettingsError("a sweep varies at least one setting")
    out = check_dir(Path(out), "--out")
    specs = [
        parse_vary(f"{key}={spec if isinstance(spec, str) else ','.join(str(v) for v in spec)}")
        for key, spec in vary.items()
    ]
    plan = SweepPlan(
        scenario, controller, duration, tuple(assignments(settings)), specs, seeds, samples, keep_traces
    )
    summary, rows = run_sweep(plan, out, backend, workers, address)
    robot = load_robot(get_scenario(scenario).robot)
    figures = summary_figures(rows, summary["varied"], list(robot.sweep_metrics), out)
    return SweepResult(summary, rows, figures)


def robustness(
    scenario: str,
    *,
    out: str | Path,
    controllers: Sequence[str] | None = None,
    seeds: int = 2,
    duration: float | None = None,
    categories: Sequence[str] | None = None,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    levels: int | None = None,
    settings: Mapping[str, Any] | None = None,
) -> dict:
    """The robot's battery per controller, scored per category (``robustness.json``, ``.md``,
    ``.png`` in ``out``), or with ``levels`` its curves (``curve_*.png``); ``settings``: every run's."""
    from cablesim.outputs import check_dir
    from cablesim.sweeps.robustness import run_battery

    out, sets = check_dir(Path(out), "--out"), tuple(assignments(settings))
    return run_battery(
        scenario, list(controllers) if controllers else None, out, seeds, duration,
        list(categories) if categories else None, backend, workers, address, levels, sets,
    )  # fmt: skip


def analyses() -> dict[str, Analysis]:
    """Every installed robot's own commands by name (the first robot's where two share one)."""
    from cablesim.robots import available_robots, load_robot

    found: dict[str, Analysis] = {}
    for robot in available_robots():
        for analysis in load_robot(robot).analyses:
            found.setdefault(analysis.name, analysis)
    return found


def analysis_scenario(name: str | None, analysis: str) -> tuple[Scenario, type[Robot], Analysis]:
    """The scenario named (or the first one whose robot offers ``analysis``), its robot and
    the robot's analysis of that name."""
    from cablesim.robots import all_scenarios, load_robot
    from cablesim.runs import get_scenario

    if name is None:
        offering = [s for s in all_scenarios().values() if _offered(load_robot(s.robot), analysis)]
        if not offering:
            raise ScenarioError(f"no installed robot offers '{analysis}'")
        scenario = offering[0]
    else:
        scenario = get_scenario(name)
    robot_cls = load_robot(scenario.robot)
    found = _offered(robot_cls, analysis)
    if found is None:
        offered = ", ".join(a.name for a in robot_cls.analyses) or "none"
        raise ScenarioError(
            f"the {scenario.robot} robot of scenario '{scenario.name}' has no '{analysis}' "
            f"(its own: {offered})"
        )
    return scenario, robot_cls, found


def _offered(robot_cls: type[Robot], analysis: str) -> Analysis | None:
    return next((a for a in robot_cls.analyses if a.name == analysis), None)


def _task_model(scenario: Scenario, robot_cls: type[Robot], settings: Mapping[str, Any] | None):
    """The scenario's task with ``task.KEY`` settings and the nominal model it compiles to; of
    the plant, only the robot itself (``plant.robot``) applies."""
    from cablesim.runs import compile_model
    from cablesim.setting_fields import apply_overrides, split_assignments

    groups = split_assignments(assignments(settings))
    plant_sets = groups.get("plant", {})
    other = [f"{g}.KEY" for g in sorted(set(groups) - {"task", "plant"})]
    other += [f"plant.{k}" for k in sorted(set(plant_sets) - {"robot"})]
    if other:
        raise SettingsError(f"only task.KEY settings and only plant.robot apply here, not {other[0]}")
    task = apply_overrides(scenario.task, groups.get("task", {}), "task")
    plant = apply_overrides(scenario.plant, plant_sets, "plant")
    return task, compile_model(robot_cls, task, plant, perturb=False)


def analyze(
    analysis: str, scenario: str | None = None, *, settings: Mapping[str, Any] | None = None, **options: Any
) -> AnalysisReport:
    """A robot's own analysis (``cablesim.analyses()`` names them; the cable robot's
    ``workspace`` and ``train-fk``) on the scenario's task with ``task.KEY`` ``settings``;
    ``options`` are the analysis's own (its ``run``'s keyword arguments). ``scenario`` None
    takes the first whose robot offers it."""
    found, robot_cls, offered = analysis_scenario(scenario, analysis)
    task, model = _task_model(found, robot_cls, settings)
    return offered.run(found, task, model, **options)


def register_controller(name: str, cls: type) -> None:
    """Make ``cls`` a controller of this process under ``name``, without an entry point
    (a sweep's worker processes do not see it: give them an entry point, or ``workers=1``)."""
    from cablesim.registry import register

    register(name, cls)


__all__ = [
    "Run", "SweepResult", "analyses", "analysis_scenario", "analyze", "controllers", "load_run", "plot",
    "prepare", "register_controller", "robustness", "run", "scenarios", "settings", "sweep",
]  # fmt: skip
