"""Trace sink: one row per controller tick -> ``trace.npz`` (plus ``event_t``, ``event_kind``,
``event_hand``, ``event_x``, ``event_z``: one row per grasp or release); metrics ->
``metrics.json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cablesim.loop import RunOutcome, Tick


class TraceSink:
    """Collects the trace in memory; writes it (also after a failure) when the run closes."""

    def __init__(self, out_dir: str | Path | None, info: dict):
        self.out_dir = Path(out_dir) if out_dir is not None else None
        self.info = info
        self.rows: dict[str, list] = {}
        self.arrays: dict[str, np.ndarray] = {}
        self.metrics: dict = {}

    def open(self, model, data, robot, n_ticks, period):
        self.robot = robot
        self.rows = {}
        self.events: list[dict] = []  # grasp / release events, with time and position

    def _add(self, key, value):
        self.rows.setdefault(key, []).append(value)

    def on_tick(self, tick: Tick, data) -> None:
        r = tick.result
        self._add("t", tick.t)
        self._add("qpos", data.qpos.copy())
        self._add("qvel", data.qvel.copy())
        self._add("command", np.atleast_1d(np.asarray(r.command, dtype=float)).copy())
        self._add("ctrl", tick.applied.copy())
        self._add("eq_active", data.eq_active.astype(np.int8).copy())
        self._add("solve_time_s", tick.wall_s)
        self._add("solver_time_s", r.solver_time_s)
        self._add("solver_iterations", r.solver_iterations)
        self._add("solver_failed", r.failed)
        self._add("status", r.status)
        self._add("cost", r.cost)
        for key, value in tick.robot_row.items():
            self._add(key, np.asarray(value, dtype=float))
        for key, value in r.extra.items():
            self._add(f"extra_{key}", np.asarray(value, dtype=float))
        self.events.extend(tick.events)

    def close(self, outcome: RunOutcome) -> None:
        self.arrays = {k: np.array(v) for k, v in self.rows.items()}
        if self.events:
            for key in ("t", "kind", "hand", "x", "z"):
                self.arrays[f"event_{key}"] = np.array([e[key] for e in self.events])
        self.metrics = self.compute_metrics(outcome)
        if self.out_dir is None:
            return
        self.out_dir.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(self.out_dir / "trace.npz", **self.arrays)
        with open(self.out_dir / "metrics.json", "w") as fh:
            json.dump(self.metrics, fh, indent=2, default=_json_default)

    def compute_metrics(self, outcome: RunOutcome) -> dict:
        a = self.arrays
        solve = a.get("solve_time_s", np.zeros(0))
        out = dict(self.info)
        out.update(
            completed=outcome.error is None,
            error=str(outcome.error) if outcome.error else None,
            ticks=outcome.ticks,
            sim_time_s=outcome.sim_time,
            wall_time_s=outcome.wall_time,
            real_time_factor=outcome.real_time_factor,
            solve_time_median_ms=float(np.median(solve) * 1e3) if solve.size else None,
            solve_time_p99_ms=float(np.percentile(solve, 99) * 1e3) if solve.size else None,
            solver_failures=int(np.sum(a["solver_failed"])) if "solver_failed" in a else 0,
        )
        solver_t = a.get("solver_time_s")
        if solver_t is not None and solver_t.size and np.any(np.isfinite(solver_t)):
            out["solver_own_time_median_ms"] = float(np.nanmedian(solver_t) * 1e3)
        if "t" in a and a["t"].size:
            out.update(self.robot.metrics(a))
        return out


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serializable: {type(obj)}")
