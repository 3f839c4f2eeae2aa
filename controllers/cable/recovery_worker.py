"""The recovery's path to rest planned in a worker process, off the tick
(controllers/cable/recovery_supervisor.py): where compute takes simulated time
(``plant.compute_latency``), the detection tick only asks for the path, and the fallback holds
the platform until it lands. The worker (a :class:`cablesim.processes.WorkerSlot`, spawned) builds
the planner once per model and settings (its compiled NLP from the cache) and reports its own
compute time with each answer, which the supervisor turns into simulated time. It answers twice:
the resting orientation nearest where the cable snapped (a statics search of tens of ms, which
the recovery then holds towards), then the path to rest (hundreds of ms)."""

from __future__ import annotations

import concurrent.futures
import hashlib
import math
import pickle
import time
from dataclasses import dataclass

import numpy as np

from cablesim.blas_threads import prefer_one_blas_thread
from cablesim.processes import WorkerSlot
from cablesim.robots.cable.five_cable_statics import tilt_grid
from controllers.cable.five_cable_recovery import rest_target
from controllers.cable.recovery_plan import RecoveryPath, RecoveryPlanner
from controllers.cable.recovery_settings import RecoverySettings


@dataclass(frozen=True)
class PlanRequest:
    """The path from ``x0`` at ``t0`` (``p0``: the position the excursion is measured from)."""

    dyn: object  # CableRobotDynamics
    settings: RecoverySettings
    t0: float
    x0: np.ndarray
    p0: np.ndarray
    failed: np.ndarray


@dataclass(frozen=True)
class PlanAnswer:
    path: RecoveryPath | None  # None: no duration of path_times gives one
    wall_s: float  # the worker's own time for it


@dataclass(frozen=True)
class TargetAnswer:
    """The resting orientation nearest the pose where the cable snapped, and its five tensions
    (None: none within the tilt bound), found before the path; the worker's time for it."""

    eta: np.ndarray | None
    tensions: np.ndarray | None
    wall_s: float


TARGET_GRID_DEG = 2.0  # the (roll, pitch) grid of the first target (the path then refines it)
TARGET_YAW_SAMPLES = 72


_planners: dict[str, RecoveryPlanner] = {}  # in the worker: one per model and settings


def _planner(dyn, settings: RecoverySettings) -> RecoveryPlanner:
    key = hashlib.sha256(pickle.dumps((dyn.params, settings))).hexdigest()
    if key not in _planners:
        _planners[key] = RecoveryPlanner(dyn, settings)
    return _planners[key]


def _build(dyn, settings: RecoverySettings) -> None:
    """The call that builds the worker's planner and pays the statics search's first-call
    costs, before the run (module level: it is pickled)."""
    _planner(dyn, settings)
    failed = np.zeros(dyn.params.tension_max.size, bool)
    failed[0] = True
    centre = np.asarray(dyn.params.anchors, float).mean(axis=0)
    _target(PlanRequest(dyn, settings, 0.0, np.zeros(12), centre, failed))


def _target(request: PlanRequest) -> TargetAnswer:
    """The call in the worker (module level: it is pickled)."""
    start = time.perf_counter()
    settings = request.settings
    pairs = tilt_grid(settings.path_tilt_max, math.radians(TARGET_GRID_DEG))
    eta, tensions = rest_target(
        request.dyn, request.failed, settings, request.p0, request.x0[3:6], pairs,
        (-math.pi, math.pi), yaw_samples=TARGET_YAW_SAMPLES,
    )  # fmt: skip
    return TargetAnswer(eta, tensions, time.perf_counter() - start)


def _plan(request: PlanRequest) -> PlanAnswer:
    """The call in the worker (module level: it is pickled)."""
    planner = _planner(request.dyn, request.settings)
    start = time.perf_counter()
    path = planner(request.t0, request.x0, request.p0, request.failed)
    return PlanAnswer(path, time.perf_counter() - start)


_worker = WorkerSlot(initializer=prefer_one_blas_thread)  # the tick's core stays the tick's


def warm(dyn, settings: RecoverySettings) -> concurrent.futures.Future:
    """Start the worker and build its planner, before the run."""
    return _worker.submit(_build, dyn, settings)


def submit(request: PlanRequest) -> tuple[concurrent.futures.Future, concurrent.futures.Future]:
    """The rest target first (tens of ms), then the path (hundreds), in the one worker."""
    return _worker.submit(_target, request), _worker.submit(_plan, request)
