"""The recovery's path to rest planned in a worker process, off the tick
(controllers/cable/recovery_supervisor.py): where compute takes simulated time
(``plant.compute_latency``), no tick of the recovery plans. The worker (a
:class:`cablesim.processes.WorkerSlot`, spawned) builds the planner once per model and settings
(its compiled NLP from the cache) and, before the run, plans one *template* per cable: the path
to rest from the start pose at rest. On detection the
recovery follows the failed cable's template, moved to where it snapped, at once, and the
worker plans the path from the state at detection (hundreds of ms); it reports its own compute
time with the answer, which the supervisor turns into simulated time."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import pickle
import time
from dataclasses import dataclass

import numpy as np

from cablesim.blas_threads import prefer_one_blas_thread
from cablesim.processes import WorkerSlot
from controllers.cable.five_cable_recovery import terminal_weight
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
class Answer:
    """A path to follow (None: none found) and the worker's own compute time for it."""

    path: RecoveryPath | None
    wall_s: float


_planners: dict[str, RecoveryPlanner] = {}  # in the worker: one per model and settings


def _planner(dyn, settings: RecoverySettings) -> RecoveryPlanner:
    key = hashlib.sha256(pickle.dumps((dyn.params, settings))).hexdigest()
    if key not in _planners:
        _planners[key] = RecoveryPlanner(dyn, settings)
    return _planners[key]


def _with_terminal(dyn, settings: RecoverySettings, path: RecoveryPath | None, failed) -> RecoveryPath | None:
    """``path`` with the recovery MPC's terminal weight at its end (off the tick)."""
    if path is None:
        return None
    weight = terminal_weight(dyn, failed, path.states[-1], path.tensions[-1], settings)
    return dataclasses.replace(path, terminal=weight)


def _templates(dyn, settings: RecoverySettings, pose: np.ndarray) -> dict[int, RecoveryPath | None]:
    """The planner built and the templates planned, per cable (by index; None: no path to rest
    from there), before the run (module level: it is pickled)."""
    planner = _planner(dyn, settings)
    x_rest = np.concatenate([pose, np.zeros(6)])
    templates = {}
    for cable in range(dyn.params.n_cables):
        failed = np.arange(dyn.params.n_cables) == cable
        templates[cable] = _with_terminal(dyn, settings, planner(0.0, x_rest, pose[:3], failed), failed)
    return templates


def _plan(request: PlanRequest) -> Answer:
    """The call in the worker (module level: it is pickled)."""
    planner = _planner(request.dyn, request.settings)
    start = time.perf_counter()
    path = planner(request.t0, request.x0, request.p0, request.failed)
    path = _with_terminal(request.dyn, request.settings, path, request.failed)
    return Answer(path, time.perf_counter() - start)


_worker = WorkerSlot(initializer=prefer_one_blas_thread)  # the tick's core stays the tick's


def templates(dyn, settings: RecoverySettings, pose: np.ndarray) -> concurrent.futures.Future:
    """Start the worker, build its planner and plan the templates from ``pose``, before the run."""
    return _worker.submit(_templates, dyn, settings, np.asarray(pose, float))


def submit(request: PlanRequest) -> concurrent.futures.Future:
    """The path, in the one worker."""
    return _worker.submit(_plan, request)
