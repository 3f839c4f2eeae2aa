"""``cablesim robustness``: a fixed battery of disturbances, run through the sweep machinery
for each controller and scored per category as a success fraction (the RealAIGym way).

The categories (each robot gives its levels and its success criterion, docs/sweeps.md, "Robustness
battery"): model mismatch (each model parameter of the plant at -30, -20, -10, +10, +20,
+30 %), sensor noise (three levels of ``plant.sensor_noise``), delay (``plant.delay``, 10 to
40 ms, compensated: the controller's setting for it set to it where the controller declares one,
``compensates["delay"]``, see :class:`cablesim.protocol.Controller`;
one uncompensated 40 ms case in its own category), pushes (three magnitudes of
``plant.push_force``), the actuators' noise and response (the robot's settings and levels;
the response compensated where the controller declares ``compensates["actuator_response"]``,
and the slowest response once uncompensated in its own category) and, for the cable robot, a
snapped cable (``plant.cable_failure``)."""

from __future__ import annotations

import json
import signal
from dataclasses import dataclass
from pathlib import Path

from cablesim import interrupt
from cablesim.errors import SettingsError, SweepInterrupted
from cablesim.sweeps.sweep import SweepPlan, run_sweep

MISMATCH_LEVELS = (-0.3, -0.2, -0.1, 0.1, 0.2, 0.3)
DELAYS_S = (0.01, 0.02, 0.03, 0.04)


@dataclass(frozen=True)
class Case:
    category: str
    label: str
    sets: tuple[str, ...]
    compensate: tuple[tuple[str, float], ...] = ()  # (what, value): set where a controller declares it


def battery(robot_cls) -> list[Case]:
    """The robot's battery: its ``robustness`` description expanded into cases."""
    spec = robot_cls.robustness
    if spec is None:
        raise SettingsError(f"the {robot_cls.name} robot has no robustness battery")
    cases = []
    for key, nominal in spec.model_parameters.items():
        for level in MISMATCH_LEVELS:
            values = [v * (1 + level) for v in (nominal if isinstance(nominal, tuple) else (nominal,))]
            text = ",".join(f"{v:.6g}" for v in values)
            cases.append(Case("model mismatch", f"{key} {level * 100:+.0f} %", (f"{key}={text}",)))
    for std in spec.sensor_noise:
        cases.append(Case("sensor noise", f"sensor_noise {std:g}", (f"plant.sensor_noise={std:g}",)))
    for delay in DELAYS_S:
        sets = (f"plant.delay={delay:g}",)
        cases.append(Case("delay", f"delay {delay * 1e3:g} ms, compensated", sets, (("delay", delay),)))
    worst = max(DELAYS_S)
    cases.append(Case("delay uncompensated", f"delay {worst * 1e3:g} ms", (f"plant.delay={worst:g}",)))
    for force in spec.push_force:
        pushes = (f"plant.push_force={force:g}", f"plant.push_duration={spec.push_duration:g}",
                  f"plant.push_interval={spec.push_interval:g}")  # fmt: skip
        cases.append(Case("pushes", f"push {force:g} N", pushes))
    key, levels = spec.actuator_noise
    for level in levels:
        cases.append(Case("actuator noise", f"{key.partition('.')[2]} {level:g}", (f"{key}={level:g}",)))
    key, levels = spec.actuator_response
    for level in levels:
        label = f"{key.partition('.')[2]} {level:g}, compensated"
        cases.append(Case("actuator response", label, (f"{key}={level:g}",), (("actuator_response", level),)))
    slowest = min(levels)
    name = f"{key.partition('.')[2]} {slowest:g}"
    cases.append(Case("actuator response uncompensated", name, (f"{key}={slowest:g}",)))
    for label, sets in spec.extra.items():
        category, _, name = label.partition(": ")
        cases.append(Case(category, name, tuple(sets)))
    return cases


def run_battery(
    scenario: str,
    controllers: list[str] | None,
    out: Path,
    seeds: int = 2,
    duration: float | None = None,
    categories: list[str] | None = None,
    backend: str = "local",
    workers: int = 1,
    address: str | None = None,
    levels: int | None = None,
    base_sets: tuple[str, ...] = (),
) -> dict:
    """The battery (``levels`` None) or its curves at ``levels`` levels per category
    (:mod:`cablesim.sweeps.robustness_curves`), for each controller; ``base_sets``
    (``KEY=VALUE``) apply to every run, before each case's own."""
    from cablesim.robots import load_robot
    from cablesim.runs import get_scenario
    from cablesim.sweeps import robustness_curves as rc

    robot_cls = load_robot(get_scenario(scenario).robot)
    spec = robot_cls.robustness
    if levels is None:
        cases: list[Case] = battery(robot_cls)
    else:
        cases = list(rc.curve_cases(robot_cls, rc.check_levels(levels), _timestep(robot_cls)))
    assert spec is not None  # battery() and curve_cases() refused a robot without one
    cases = _selected(cases, categories)
    controllers = controllers or list(spec.controllers)
    duration = spec.duration if duration is None else duration
    first_seed = 0 if levels is None else rc.EVALUATION_SEED
    runs_of = {c: _runs_of_cases(c, cases) for c in controllers}
    rows_of: dict[str, list[dict]] = {}
    with interrupt.handle_signals():  # one stop request ends the whole battery
        for controller in controllers:
            plan = SweepPlan(scenario, controller, duration, base_sets, [], seeds, first_seed=first_seed)
            rows_of[controller] = _run_controller(plan, cases, runs_of, out, backend, workers, address)
    criterion = " ".join((robot_cls.robustness_success.__doc__ or "").split())
    head = {"scenario": scenario, "duration_s": duration, "seeds": seeds, "criterion": criterion}
    if base_sets:
        head["settings"] = list(base_sets)
    if levels is not None:
        units = {**rc.UNITS, **{c: unit for c, (_, _, _, unit) in spec.curves.items()}}
        curves = {c: rc.curves(robot_cls, cases, rows_of[c], runs_of[c][1]) for c in controllers}
        return rc.write(
            {**head, "first_seed": first_seed, "levels": levels, "units": units, "curves": curves}, out
        )
    result = {**head, **_battery_scores(robot_cls, cases, rows_of, runs_of)}
    (out / "robustness.json").write_text(json.dumps(result, indent=2))
    (out / "robustness.md").write_text(markdown(result))
    result["figure"] = str(figure(result, out))
    return result


def _selected(cases: list[Case], categories: list[str] | None) -> list[Case]:
    """The cases of the named categories (None: all); an unknown name refused."""
    if not categories:
        return cases
    known = sorted({c.category for c in cases})
    unknown = [c for c in categories if c not in known]
    if unknown:
        raise SettingsError(f"unknown battery category {unknown[0]!r}; choose from: {', '.join(known)}")
    return [c for c in cases if c.category in categories]


def _run_controller(plan: SweepPlan, cases: list[Case], runs_of: dict, out: Path, backend, workers, address):
    """The plan's controller's distinct runs through the sweep (rows with their category and
    label); a stop request is reported for the whole battery."""
    controller = str(plan.controller)
    kept = runs_of[controller][0]  # (case index, its settings for this controller)
    plan.extra_columns = {
        j: {"category": cases[i].category, "case_label": cases[i].label} for j, (i, _) in enumerate(kept)
    }
    try:
        _, rows = run_sweep(plan, out / controller, backend, workers, address, cases=[s for _, s in kept])
        return rows
    except SweepInterrupted as exc:
        done = sum(len(list((out / c / "rows").glob("*.json"))) for c in runs_of)
        total = sum(len(k) for k, _ in runs_of.values()) * plan.seeds
        raise SweepInterrupted(
            f"interrupted by {signal.Signals(exc.signum).name} after {done} of {total} runs "
            f"(rows kept in {out}); the same command resumes",
            exc.signum,
        ) from None


def _battery_scores(robot_cls, cases: list[Case], rows_of: dict, runs_of: dict) -> dict:
    """The battery's cases, its scores per controller and category, and its successes per case."""
    per_case: dict[int, dict[str, tuple[int, int]]] = {}
    for controller, rows in rows_of.items():
        for i, score in _case_scores(robot_cls, cases, rows, runs_of[controller][0]).items():
            per_case.setdefault(i, {})[controller] = score
    return {
        "cases": [
            {"category": c.category, "label": c.label, "sets": list(c.sets), "compensate": dict(c.compensate)}
            for c in cases
        ],
        "scores": {c: _category_scores(robot_cls, cases, rows) for c, rows in rows_of.items()},
        "per_case": [
            {"category": c.category, "label": c.label, **{k: list(v) for k, v in per_case[i].items()}}
            for i, c in enumerate(cases)
        ],
    }


def _timestep(robot_cls) -> float:
    return float(robot_cls.model_spec().option.timestep)


def _category_scores(robot_cls, cases: list[Case], rows: list[dict]) -> dict[str, dict]:
    """Runs, successes and their fraction per category."""
    per = {}
    for category in dict.fromkeys(c.category for c in cases):
        mine = [r for r in rows if r["category"] == category]
        wins = _successes(robot_cls, mine)
        per[category] = {"runs": len(mine), "successes": wins, "score": wins / len(mine) if mine else None}
    return per


def _case_scores(robot_cls, cases: list[Case], rows: list[dict], kept) -> dict[int, tuple[int, int]]:
    """(successes, runs) per case of the battery (none for a case the controller does not run)."""
    index = {j: i for j, (i, _) in enumerate(kept)}
    out = {}
    for i in range(len(cases)):
        mine = [r for r in rows if index[r["case"]] == i]
        out[i] = (_successes(robot_cls, mine), len(mine))
    return out


def _runs_of_cases(controller: str, cases: list[Case]) -> tuple[list[tuple[int, dict]], dict[int, int]]:
    """(index, settings) of the cases this controller runs: each case's settings plus the
    compensations the controller declares (``compensates``: what -> its setting), without a case
    that then repeats an earlier one (a controller that compensates no delay runs its delay
    cases uncompensated, so the uncompensated case is theirs already and it gets no score of
    its own); and for every case, the index of its run in that list."""
    from cablesim.registry import load_controller_class

    declared = getattr(load_controller_class(controller), "compensates", {})
    seen: dict[tuple, int] = {}
    kept: list[tuple[int, dict]] = []
    kept_of: dict[int, int] = {}  # case index -> the index of its run in ``kept``
    for i, case in enumerate(cases):
        sets = dict(s.split("=", 1) for s in case.sets)
        for what, value in case.compensate:
            if what in declared:
                sets[f"controller.{declared[what]}"] = f"{value:g}"
        key = tuple(sorted(sets.items()))
        if key not in seen:
            seen[key] = len(kept)
            kept.append((i, sets))
        kept_of[i] = seen[key]
    return kept, kept_of


def _successes(robot_cls, rows: list[dict]) -> int:
    """Runs that completed and meet the robot's success criterion."""
    return sum(bool(r["status"] == "ok" and robot_cls.robustness_success(r)) for r in rows)


def markdown(result: dict) -> str:
    categories = list(next(iter(result["scores"].values())))
    lines = [
        f"Robustness battery of `{result['scenario']}`, {result['duration_s']:g} s runs, "
        f"{result['seeds']} seed(s) per case"
        + "".join(f", `{item}`" for item in result.get("settings", []))
        + f". Success: {result['criterion']}",
        "",
        "| controller | " + " | ".join(categories) + " |",
        "|---|" + "---|" * len(categories),
    ]
    for controller, per in result["scores"].items():
        cells = [
            f"{per[c]['score']:.2f} ({per[c]['successes']}/{per[c]['runs']})" if per[c]["runs"] else "–"
            for c in categories
        ]
        lines.append(f"| {controller} | " + " | ".join(cells) + " |")
    controllers = list(result["scores"])
    lines += [
        "",
        "Successes per case (of its seeds):",
        "",
        "| category | case | " + " | ".join(controllers) + " |",
        "|---|---|" + "---|" * len(controllers),
    ]
    for case in result["per_case"]:
        cells = [f"{case[c][0]}/{case[c][1]}" if case[c][1] else "–" for c in controllers]
        lines.append(f"| {case['category']} | {case['label']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(result: dict, out: Path) -> Path:
    import numpy as np

    from cablesim.figures import plt, save

    controllers = list(result["scores"])
    categories = list(result["scores"][controllers[0]])
    fig, ax = plt.subplots(figsize=(max(6.0, 1.6 * len(categories) * max(1, len(controllers)) / 2), 4.0),
                           constrained_layout=True)  # fmt: skip
    width = 0.8 / len(controllers)
    x = np.arange(len(categories))
    for i, controller in enumerate(controllers):
        values = [result["scores"][controller][c]["score"] or 0.0 for c in categories]
        ax.bar(x + (i - (len(controllers) - 1) / 2) * width, values, width, label=controller)
    ax.set_xticks(x, categories)
    ax.set_ylim(0, 1.05)
    ax.set_ylabel("success fraction")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(loc="best")
    fig.suptitle(f"Robustness battery: {result['scenario']}")
    return save(fig, out / "robustness.png")
