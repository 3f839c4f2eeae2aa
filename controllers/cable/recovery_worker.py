"""The recovery's path to rest planned in a worker process, off the tick
(controllers/cable/recovery_supervisor.py): where compute takes simulated time
(``plant.compute_latency``), no tick of the recovery plans. The worker (a
:class:`cablesim.processes.WorkerSlot`, spawned) builds the planner once per model and settings
(its compiled NLP from the cache) and, before the run, the *templates*: for each cable, the
paths to rest from the reference's states every ``template_every`` s (about a minute for the
paper's 6 s, then read from the user cache, keyed by the model, the settings that shape a path
and those states). On detection the recovery follows the failed cable's template of the nearest
time, moved to where it snapped, at once, and the worker plans the path from the state at
detection (hundreds of ms); it reports its own compute time with the answer, which the
supervisor turns into simulated time."""

from __future__ import annotations

import concurrent.futures
import dataclasses
import hashlib
import pickle
import sys
import time
from dataclasses import dataclass

import numpy as np

from cablesim.blas_threads import prefer_one_blas_thread
from cablesim.cache import cache_key, cache_path, load_arrays, save_arrays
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


TEMPLATE_FORMAT = 1  # bump when the planner's problem changes: older cached templates are not read
RECOVERY_PATH_FIELDS = ("t0", "step", "states", "tensions", "excursion", "terminal")  # a template's arrays


def _templates(dyn, settings: RecoverySettings, times: np.ndarray, states: np.ndarray) -> dict[int, list]:
    """The templates per cable (by index): the paths to rest from each of ``states`` (at
    ``times``) that have one, read from the cache or planned there (module level: it is pickled)."""
    key = cache_key(
        "recovery-templates", TEMPLATE_FORMAT, hashlib.sha256(pickle.dumps(dyn.params)).hexdigest(),
        settings.path_shaping(), times.tolist(), states.tolist(),
    )  # fmt: skip
    entry = cache_path("recovery-templates", key, ".npz")
    saved = load_arrays(entry, ("cable", *RECOVERY_PATH_FIELDS))
    if saved is None:
        paths = _plan_templates(dyn, settings, times, states)
        saved = {name: np.array([getattr(p, name) for _, p in paths]) for name in RECOVERY_PATH_FIELDS}
        saved["cable"] = np.array([cable for cable, _ in paths], int)
        save_arrays(entry, saved)
    templates: dict[int, list] = {cable: [] for cable in range(dyn.params.n_cables)}
    for i, cable in enumerate(saved["cable"]):
        templates[int(cable)].append(RecoveryPath(**{name: saved[name][i] for name in RECOVERY_PATH_FIELDS}))
    return templates


def _plan_templates(dyn, settings, times, states) -> list[tuple[int, RecoveryPath]]:
    """(cable, path) for every cable and start that has a path to rest."""
    planner = _planner(dyn, settings)
    cables = range(dyn.params.n_cables)
    print(
        f"cablesim: planning the snapped-cable recovery's {len(times) * len(cables)} templates "
        "(once: then cached)", file=sys.stderr, flush=True,
    )  # fmt: skip
    paths = []
    for cable in cables:
        failed = np.arange(dyn.params.n_cables) == cable
        for t, x in zip(times, states, strict=True):
            path = _with_terminal(dyn, settings, planner(float(t), x, x[:3], failed), failed)
            if path is not None:
                paths.append((cable, path))
    return paths


def _plan(request: PlanRequest) -> Answer:
    """The call in the worker (module level: it is pickled)."""
    planner = _planner(request.dyn, request.settings)
    start = time.perf_counter()
    path = planner(request.t0, request.x0, request.p0, request.failed)
    path = _with_terminal(request.dyn, request.settings, path, request.failed)
    return Answer(path, time.perf_counter() - start)


_worker = WorkerSlot(initializer=prefer_one_blas_thread)  # the tick's core stays the tick's


def templates(dyn, settings: RecoverySettings, times, states) -> concurrent.futures.Future:
    """Start the worker, build its planner and plan the templates from ``states``, before the run."""
    return _worker.submit(_templates, dyn, settings, np.asarray(times, float), np.asarray(states, float))


def submit(request: PlanRequest) -> concurrent.futures.Future:
    """The path, in the one worker."""
    return _worker.submit(_plan, request)
