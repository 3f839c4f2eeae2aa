"""The swing planner's worker process: replans of ``swing-rti`` run there, off the tick.

One worker per process, shared by every swing-rti run in it (a sweep's runs reuse the worker
and the NLPs it has built). It is spawned (a fresh process: no locks inherited), born with
Ctrl+C ignored (the run stops it) and dies with its parent (:func:`cablesim.processes.spawn_pool`).
It is shut down before a process that exits joins its children (a sweep's worker process would
wait for it for ever: its atexit hooks never run), and before the queues' own finalizers
(priority 10) close the pipe the stop goes through. A broken worker is replaced once.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing.util
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass

import numpy as np

from cablesim.processes import spawn_pool
from cablesim.robots.brachiation.dynamics import LinkChain
from controllers.brachiation.swing_plan import PlannerSettings, SwingPlan, plan_swing


@dataclass(frozen=True)
class ReplanRequest:
    """One replan: from ``start`` back onto the gait ``guess`` (its body state ``end_body`` at
    the end); ``line`` is the line's height above the fixed hand."""

    chain: LinkChain
    spacing: float
    u_max: float
    theta_max: float
    settings: PlannerSettings
    start: np.ndarray
    end_body: np.ndarray
    guess: SwingPlan
    line: float

    def plan(self) -> SwingPlan:
        return plan_swing(
            self.chain, self.spacing, self.u_max, self.theta_max, self.settings, kind="replan",
            start=self.start, end_body=self.end_body, guess=self.guess, cache=False, line=self.line,
        )  # fmt: skip


def _plan(request: ReplanRequest) -> SwingPlan:
    """The call in the worker (module level: it is pickled)."""
    return request.plan()


_worker: concurrent.futures.ProcessPoolExecutor | None = None


def submit(request: ReplanRequest) -> concurrent.futures.Future:
    """``request`` planned in this process's planner worker (started on first use)."""
    global _worker
    for _ in range(2):
        if _worker is None:
            _worker = spawn_pool(1)
            multiprocessing.util.Finalize(
                None, _worker.shutdown, kwargs={"cancel_futures": True}, exitpriority=100
            )
        try:
            return _worker.submit(_plan, request)
        except BrokenProcessPool:
            _worker = None
    raise BrokenProcessPool("the planner's worker could not be started")
