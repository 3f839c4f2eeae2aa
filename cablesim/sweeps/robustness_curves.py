"""``cablesim robustness SCENARIO --levels N``: each category of the battery swept from its
nominal value to its largest at N evenly spaced levels, the success fraction per level, and the
category's score as the mean over its levels (RealAIGym's robustness protocol).

The ranges (the robot's :class:`~cablesim.protocol.RobustnessLevels`; docs/sweeps.md): model
mismatch from -30 % to +30 % of each parameter, sensor noise, pushes and the actuators' noise
from 0 to the battery's largest level, the delay from 0 to 40 ms (compensated where the
controller declares it, and once uncompensated), the actuators' response from its slowest to
its fastest level (compensated, and once uncompensated), and the robot's own curves
(``curves``). Runs draw seeds from :data:`EVALUATION_SEED` on, which no test uses."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cablesim.errors import SettingsError
from cablesim.sweeps.robustness import DELAYS_S, MISMATCH_LEVELS, Case

MIN_LEVELS, MAX_LEVELS = 2, 101
EVALUATION_SEED = 10_000  # curves draw seeds 10000, 10001, ...: no test uses them
BREAKS_BELOW = 0.9


@dataclass(frozen=True)
class CurveCase(Case):
    level: float = 0.0
    level_index: int = 0


def check_levels(levels: int) -> int:
    if isinstance(levels, bool) or not isinstance(levels, int) or not MIN_LEVELS <= levels <= MAX_LEVELS:
        raise SettingsError(f"--levels must be an integer in [{MIN_LEVELS}, {MAX_LEVELS}], got {levels!r}")
    return levels


def _axis(low: float, high: float, levels: int) -> list[float]:
    return [float(v) for v in np.linspace(low, high, levels)]


def _steps(value: float, timestep: float) -> float:
    """A delay as a whole number of physics steps (``plant.delay`` must be one)."""
    return round(value / timestep) * timestep


def _settings_curve(category: str, key: str, axis: list[float], compensate: str = "", extra=()):
    """One case per level that sets ``key`` to it (and ``compensate`` to it where declared)."""
    name = key.partition(".")[2]
    for k, level in enumerate(axis):
        comp = ((compensate, level),) if compensate else ()
        yield CurveCase(category, f"{name} {level:.4g}", (f"{key}={level:.6g}", *extra), comp, level, k)


def curve_cases(robot_cls, levels: int, timestep: float) -> list[CurveCase]:
    """Every (category, level, case) of the curves, in category order."""
    spec = robot_cls.robustness
    if spec is None:
        raise SettingsError(f"the {robot_cls.name} robot has no robustness battery")
    check_levels(levels)
    cases: list[CurveCase] = []
    worst = max(abs(m) for m in MISMATCH_LEVELS)
    for k, level in enumerate(_axis(-worst, worst, levels)):
        for key, nominal in spec.model_parameters.items():
            values = [v * (1 + level) for v in (nominal if isinstance(nominal, tuple) else (nominal,))]
            sets = (f"{key}={','.join(f'{v:.6g}' for v in values)}",)
            cases.append(CurveCase("model mismatch", f"{key} {level * 100:+.1f} %", sets, (), level, k))
    cases += _settings_curve("sensor noise", "plant.sensor_noise", _axis(0.0, max(spec.sensor_noise), levels))
    delays = sorted({_steps(d, timestep) for d in _axis(0.0, max(DELAYS_S), levels)})
    cases += _settings_curve("delay", "plant.delay", delays, compensate="delay")
    cases += _settings_curve("delay uncompensated", "plant.delay", delays)
    pulses = (f"plant.push_duration={spec.push_duration:g}", f"plant.push_interval={spec.push_interval:g}")
    cases += _settings_curve(
        "pushes", "plant.push_force", _axis(0.0, max(spec.push_force), levels), extra=pulses
    )
    key, noise = spec.actuator_noise
    if key:
        cases += _settings_curve("actuator noise", key, _axis(0.0, max(noise), levels))
    key, response = spec.actuator_response
    if key:
        axis = _axis(min(response), max(response), levels)
        cases += _settings_curve("actuator response", key, axis, compensate="actuator_response")
        cases += _settings_curve("actuator response uncompensated", key, axis)
    for category, (low, high, make, _) in spec.curves.items():
        for k, level in enumerate(_axis(low, high, levels)):
            cases += [CurveCase(category, label, tuple(sets), (), level, k) for label, sets in make(k, level)]
    return cases


def curves(robot_cls, cases: list, rows: list[dict], kept_of: dict[int, int]) -> dict[str, dict]:
    """Per category: its levels, the success fraction at each, the score (their mean) and the
    level at which success first falls below :data:`BREAKS_BELOW` (None: never). ``kept_of``
    maps each case to the run it shares with any case of the same settings (the nominal run is
    every category's level 0). A category whose every run is another category's (a delay that
    the controller does not compensate) gets no curve of its own."""
    from cablesim.sweeps.robustness import _successes

    by_kept: dict[int, list[dict]] = {}
    for row in rows:
        by_kept.setdefault(row["case"], []).append(row)
    owner: dict[int, str] = {}
    for i, c in enumerate(cases):
        owner.setdefault(kept_of[i], c.category)
    out: dict[str, dict] = {}
    for category in dict.fromkeys(c.category for c in cases):
        mine = [(i, c) for i, c in enumerate(cases) if c.category == category]
        if category != cases[0].category and all(owner[kept_of[i]] != category for i, _ in mine):
            out[category] = {"levels": sorted({c.level for _, c in mine}), "success": [], "runs": [],
                             "score": None, "breaks_at": None}  # fmt: skip
            continue
        axis = sorted({c.level for _, c in mine})
        success: list[float] = []
        runs: list[int] = []
        for level in axis:
            level_rows = [r for i, c in mine if c.level == level for r in by_kept.get(kept_of[i], [])]
            runs.append(len(level_rows))
            success.append(_successes(robot_cls, level_rows) / len(level_rows) if level_rows else math.nan)
        breaks = next((lv for lv, s in zip(axis, success, strict=True) if s < BREAKS_BELOW), None)
        out[category] = {
            "levels": axis,
            "success": success,
            "runs": runs,
            "score": float(np.nanmean(success)) if not all(math.isnan(s) for s in success) else None,
            "breaks_at": breaks,
        }
    return out


def markdown(result: dict) -> str:
    per = result["curves"]
    categories = list(next(iter(per.values())))
    lines = [
        f"Robustness curves of `{result['scenario']}`: {result['levels']} levels per category, "
        f"{result['duration_s']:g} s runs, {result['seeds']} seed(s) per case from seed "
        f"{result['first_seed']}. Score: the mean success over the levels; in brackets, the level "
        f"at which success first falls below {BREAKS_BELOW:g} (none: it never does). Success: "
        f"{result['criterion']}",
        "",
        "| controller | " + " | ".join(categories) + " |",
        "|---|" + "---|" * len(categories),
    ]
    for controller, curves_ in per.items():
        cells = []
        for c in categories:
            curve = curves_[c]
            if curve["score"] is None:
                cells.append("–")
                continue
            breaks = "none" if curve["breaks_at"] is None else f"{curve['breaks_at']:.3g}"
            cells.append(f"{curve['score']:.2f} ({breaks})")
        lines.append(f"| {controller} | " + " | ".join(cells) + " |")
    lines += ["", "Levels per category (the x axis of its figure): " + "; ".join(
        f"{c}: {result['units'].get(c, '')} {per[next(iter(per))][c]['levels'][0]:.3g} to "
        f"{per[next(iter(per))][c]['levels'][-1]:.3g}" for c in categories)]  # fmt: skip
    return "\n".join(lines) + "\n"


UNITS = {
    "model mismatch": "relative",
    "sensor noise": "std",
    "delay": "s",
    "delay uncompensated": "s",
    "pushes": "N",
    "actuator noise": "std",
    "actuator response": "k",
    "actuator response uncompensated": "k",
}


def slug(category: str) -> str:
    return "".join(ch if ch.isalnum() else "_" for ch in category).strip("_")


def figures(result: dict, out: Path) -> list[Path]:
    """One figure per category: success against level, one line per controller."""
    from cablesim.figures import plt, save

    per = result["curves"]
    paths = []
    for category in next(iter(per.values())):
        fig, ax = plt.subplots(figsize=(5.0, 3.4), constrained_layout=True)
        for controller, curves_ in per.items():
            curve = curves_[category]
            if curve["score"] is not None:
                ax.plot(curve["levels"], curve["success"], marker="o", ms=3, label=controller)
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel(f"{category} ({result['units'].get(category, 'level')})")
        ax.set_ylabel("success fraction")
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left")
        ax.set_title(f"{result['scenario']}: {category}")
        paths.append(save(fig, out / f"curve_{slug(category)}.png"))
    return paths


def write(result: dict, out: Path) -> dict:
    (out / "robustness.json").write_text(json.dumps(result, indent=2))
    (out / "robustness.md").write_text(markdown(result))
    result["figures"] = [str(p) for p in figures(result, out)]
    result["figure"] = ", ".join(result["figures"])
    return result
