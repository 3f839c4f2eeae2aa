"""One run of a sweep: a pure function of (scenario, controller, duration, settings, seed)
through the same path as ``cablesim run`` (``prepare`` + ``simulate`` + the trace sink), so its
metrics equal that run's, bit for bit for everything but wall-clock figures."""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from cablesim.blas_threads import BLAS_THREAD_VARIABLES

# The loop's metrics that measure wall time and so differ between two runs of the same
# settings; a robot adds its own (``wall_clock_metrics``).
WALL_CLOCK_METRICS = (
    "wall_time_s",
    "real_time_factor",
    "controller_time_median_ms",
    "controller_time_p99_ms",
    "solver_own_time_median_ms",
    "run_wall_s",
)


def wall_clock_metrics(robot_cls) -> tuple[str, ...]:
    """Every wall-clock metric of a run of this robot: the loop's and the robot's."""
    return (*WALL_CLOCK_METRICS, *robot_cls.wall_clock_metrics)


@dataclass(frozen=True)
class RunRequest:
    scenario: str
    controller: str | None
    duration: float | None
    sets: tuple[str, ...]
    seed: int
    case: int = 0  # the case's index in the sweep
    varied: tuple[tuple[str, str], ...] = ()  # (key, value) of the settings the sweep varies
    trace_dir: str | None = None  # keep the run's trace.npz and metrics.json here

    @property
    def run_id(self) -> str:
        """A hash of what determines the run (not where its trace goes)."""
        text = json.dumps([self.scenario, self.controller, self.duration, sorted(self.sets), self.seed])
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def to_json(self) -> dict:
        return asdict(self)


def limit_blas_threads() -> None:
    """One BLAS thread per worker: the workers are the parallelism."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ[name] = "1"
    try:
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)
    except ImportError:  # threadpoolctl comes with scikit-learn; the variables still apply
        pass


def _scalar(value) -> bool:
    return value is None or isinstance(value, bool | int | float | str)


def execute(request: RunRequest) -> dict:
    """Run it; never raises for the run's own failure: a failed run is a row with its error."""
    from cablesim.errors import CablesimError, RunInterrupted
    from cablesim.runs import prepare
    from cablesim.sinks.trace import TraceSink

    start = time.perf_counter()
    row: dict = {"run_id": request.run_id, "case": request.case, **dict(request.varied), "seed": request.seed}
    try:
        run = prepare(
            request.scenario, request.controller, request.duration, list(request.sets), request.seed
        )
        out = Path(request.trace_dir) if request.trace_dir else None
        if out is not None:
            out.mkdir(parents=True, exist_ok=True)
        sink = TraceSink(out, run.info())
        outcome = run.simulate([sink])
        if isinstance(outcome.error, RunInterrupted):
            raise outcome.error  # not a finished run: no row
        metrics = sink.metrics
        row["status"] = "ok" if outcome.error is None else "failed"
        row["error"] = str(outcome.error) if outcome.error else ""
        row["health"] = metrics["health"]["status"]
        row["health_reasons"] = "; ".join(metrics["health"]["reasons"])
        for key, value in metrics.items():
            if key not in row and _scalar(value):
                row[key] = None if isinstance(value, float) and not math.isfinite(value) else value
    except RunInterrupted:
        raise
    except CablesimError as exc:
        row.update(status="error", error=str(exc), health="failed")
    except Exception as exc:  # a plugin's own bug: a row, not a stopped sweep
        row.update(status="error", error=f"{type(exc).__name__}: {exc}", health="failed")
    row["run_wall_s"] = time.perf_counter() - start
    return row
