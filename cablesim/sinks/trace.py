"""Trace sink: one row per controller tick -> ``trace.npz``; metrics -> ``metrics.json``.

The trace layout, in one place (docs/cli.md, "Trace", lists the same):

* loop columns, one row per tick: :data:`LOOP_SCHEMA`;
* the robot's own columns and per-run constants (``const_*``): its ``trace_schema``;
* events (grasp, release, ...), one row each: ``event_tick`` (the tick in whose physics
  interval it happened), ``event_t``, ``event_kind`` and one ``event_<field>`` per field;
* ``robot`` (the robot's registered name) and ``run_json`` (the run's description and outcome).

``metrics.json`` is :func:`metrics_from_trace` of exactly these arrays, so the two cannot
disagree; ``cablesim.sinks.trace.metrics_from_trace(np.load("trace.npz"))`` recomputes it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cablesim.loop import RunOutcome, Tick
from cablesim.robots import load_robot

LOOP_SCHEMA = {
    "t": "simulated time at the tick (s)",
    "qpos": "MuJoCo qpos at the tick",
    "qvel": "MuJoCo qvel at the tick",
    "command": "the controller's command, before the robot clamps it",
    "ctrl": "the command applied (data.ctrl in the robot's units, e.g. N or N m)",
    "eq_active": "MuJoCo equality constraints active at the tick (0/1)",
    "controller_wall_time_s": "wall time of the controller's step call (s)",
    "solver_own_time_s": "the solver's own time as it reports it (s, NaN: no solver)",
    "solver_iterations": "solver iterations",
    "solver_failed": "the tick's status is a failure (fallback, failed, unconverged)",
    "status": "the tick's status (cablesim.protocol.Status values)",
    "status_detail": "the solver's own status words",
    "cost": "the controller's objective value (NaN: none)",
    "extra_*": "a controller's own per-tick figures",
}


INTEGER_COLUMNS = {"eq_active": np.int8, "solver_iterations": np.int64, "solver_failed": bool}


class TraceSink:
    """Collects the trace in memory; writes it (also after a failure) when the run closes."""

    def __init__(self, out_dir: str | Path | None, info: dict, model_xml: str = ""):
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.info = info
        self.model_xml = model_xml  # written as model.xml beside the trace
        self.arrays: dict[str, np.ndarray] = {}
        self.metrics: dict = {}
        self.columns: dict[str, np.ndarray] = {}  # preallocated on the first tick

    def open(self, model, data, robot, n_ticks, period):
        self.robot = robot
        self.n_ticks = n_ticks
        self.columns = {}
        self.text: dict[str, list[str]] = {"status": [], "status_detail": []}
        self.ticks = 0
        self.event_lists: list[tuple[int, list[dict]]] = []

    def _allocate(self, values: dict) -> None:
        """One array of n_ticks rows per numeric column, shaped by the first tick's values."""
        self.columns = {}
        for key, value in values.items():
            self._add_column(key, value)

    def _add_column(self, key: str, value) -> None:
        """A column that appears mid-run (a controller's fallback figure): NaN (0 for integer
        columns) on the ticks before it."""
        dtype = INTEGER_COLUMNS.get(key, float)
        fill = np.nan if dtype is float else 0
        self.columns[key] = np.full((self.n_ticks, *np.shape(value)), fill, dtype=dtype)

    def on_tick(self, tick: Tick, data) -> None:
        r = tick.result
        values = {
            "t": tick.t,
            "qpos": data.qpos,
            "qvel": data.qvel,
            "command": r.command,
            "ctrl": tick.applied,
            "eq_active": data.eq_active,
            "controller_wall_time_s": tick.wall_s,
            "solver_own_time_s": r.solver_time_s,
            "solver_iterations": r.solver_iterations,
            "solver_failed": r.failed,
            "cost": r.cost,
            **tick.robot_row,
        }
        for key, value in r.extra.items():
            values[f"extra_{key}"] = value
        if not self.columns:
            self._allocate(values)
        k = tick.index
        columns = self.columns
        for key, value in values.items():
            if key not in columns:
                self._add_column(key, value)
            columns[key][k] = value
        self.text["status"].append(str(r.status))
        self.text["status_detail"].append(r.detail)
        self.ticks = k + 1
        self.event_lists.append((k, tick.events))  # complete once the tick has run

    def close(self, outcome: RunOutcome) -> None:
        a: dict[str, Any] = {k: v[: self.ticks] for k, v in self.columns.items()}
        a.update({k: np.array(v, dtype=str) for k, v in self.text.items()})
        a.setdefault("t", np.zeros(0))
        a.update(self.robot.constants())
        events = [(k, e) for k, evs in self.event_lists for e in evs]
        if events:
            a["event_tick"] = np.array([k for k, _ in events])
            for key in events[0][1]:
                a[f"event_{key}"] = np.array([e[key] for _, e in events])
        a["robot"] = np.array(self.robot.name)
        run = dict(
            self.info,
            completed=outcome.error is None,
            error=str(outcome.error) if outcome.error else None,
            ticks=outcome.ticks,
            sim_time_s=outcome.sim_time,
            wall_time_s=outcome.wall_time,
            real_time_factor=outcome.real_time_factor,
        )
        a["run_json"] = np.array(json.dumps(run, default=_json_default))
        self.arrays = a
        self.metrics = metrics_from_trace(a)
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(self.out_dir / "trace.npz", **a)
        with open(self.out_dir / "metrics.json", "w") as fh:
            json.dump(self.metrics, fh, indent=2, default=_json_default, allow_nan=False)
        if self.model_xml:
            (self.out_dir / "model.xml").write_text(self.model_xml)


def events_from_trace(trace: Mapping[str, np.ndarray]) -> list[dict]:
    """The event rows of a trace as dicts (``tick``, ``t``, ``kind`` and the robot's fields)."""
    keys = [k for k in trace if k.startswith("event_")]
    if "event_t" not in trace:
        return []
    n = len(trace["event_t"])
    return [{k[len("event_") :]: trace[k][i].item() for k in keys} for i in range(n)]


def metrics_from_trace(trace: Mapping[str, np.ndarray]) -> dict:
    """metrics.json of a trace: the run's description and outcome, the loop's figures and the
    robot's metrics, from the arrays alone."""
    out = json.loads(str(trace["run_json"]))
    wall = trace.get("controller_wall_time_s", np.zeros(0))
    out.update(
        controller_time_median_ms=float(np.median(wall) * 1e3) if wall.size else None,
        controller_time_p99_ms=float(np.percentile(wall, 99) * 1e3) if wall.size else None,
        solver_failures=int(np.sum(trace["solver_failed"])) if "solver_failed" in trace else 0,
    )
    out.update(latency_metrics(trace, out.get("period_s")))
    own = trace.get("solver_own_time_s")
    if own is not None and own.size and np.any(np.isfinite(own)):
        out["solver_own_time_median_ms"] = float(np.nanmedian(own) * 1e3)
    robot = load_robot(str(trace["robot"]))
    if "t" in trace and trace["t"].size:
        out.update(robot.metrics(trace))
    out, nonfinite = _strict(out)
    out["health"] = run_health(out, robot.health)
    if nonfinite:
        out["nonfinite_as_null"] = nonfinite
    return out


def latency_metrics(trace: Mapping[str, np.ndarray], period: float | None) -> dict:
    """``plant.compute_latency``'s figures: the latency's median, p99 and max over the ticks
    that computed, the ticks whose latency exceeded the period and the busy ticks they left."""
    latency = trace.get("compute_latency_s")
    if latency is None:
        return {}
    computed = latency[np.isfinite(latency)]
    if not computed.size:
        return {}
    return {
        "compute_latency_median_s": float(np.median(computed)),
        "compute_latency_p99_s": float(np.percentile(computed, 99)),
        "compute_latency_max_s": float(computed.max()),
        "compute_overrun_ticks": int(np.sum(computed > period + 1e-12)) if period else 0,
        "compute_busy_ticks": int(np.sum(trace["compute_busy"] > 0)),
    }


def run_health(metrics: dict, robot_health=None) -> dict:
    """``ok``, ``degraded`` or ``failed``, with the reasons (docs/reliability.md, "Run health"): the loop's
    criteria (0 ticks, an error or interrupt, solver failures, non-finite figures) and the
    robot's own."""
    reasons: list[tuple[str, str]] = []
    ticks = metrics.get("ticks", 0)
    if metrics.get("error"):
        reasons.append(("failed", metrics["error"]))
    if ticks == 0:
        reasons.append(("failed", "0 ticks ran"))
    failures = metrics.get("solver_failures", 0)
    if ticks and failures:
        level = "failed" if failures > FAILED_FRACTION * ticks else "degraded"
        reasons.append((level, f"{failures} of {ticks} ticks had a failed solve or a fallback"))
    if robot_health is not None:
        reasons.extend(robot_health(metrics))
    levels = {level for level, _ in reasons}
    status = "failed" if "failed" in levels else "degraded" if levels else "ok"
    return {"status": status, "reasons": [f"{level}: {why}" for level, why in reasons]}


FAILED_FRACTION = 0.25  # solver failures on more than this share of the ticks: "failed"


def _strict(value, path: str = ""):
    """``value`` with every non-finite float replaced by None (strict JSON), and the paths."""
    if isinstance(value, dict):
        out, bad = {}, []
        for k, v in value.items():
            out[k], sub = _strict(v, f"{path}.{k}" if path else str(k))
            bad.extend(sub)
        return out, bad
    if isinstance(value, list | tuple):
        items = [_strict(v, f"{path}[{i}]") for i, v in enumerate(value)]
        return [v for v, _ in items], [p for _, sub in items for p in sub]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None, [path]
    return value, []


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj)}")
