"""The swing planner's worker process: replans of ``swing-rti`` run there, off the tick.

One worker per process, shared by every swing-rti run in it (a sweep's runs reuse the worker
and the NLPs it has built). It is spawned (a fresh process: no locks inherited), born with
Ctrl+C ignored (the run stops it) and dies with its parent (:func:`cablesim.processes.spawn_pool`).
It is a :class:`cablesim.processes.WorkerSlot`: shut down before its process exits, replaced
once if broken.
"""

from __future__ import annotations

import concurrent.futures
from dataclasses import dataclass

import numpy as np

from cablesim.processes import WorkerSlot
from cablesim.robots.brachiation.dynamics import LinkChain
from controllers.brachiation.swing_plan import PlannerSettings, SwingPlan, plan_swing


@dataclass(frozen=True)
class ReplanRequest:
    """One replan: from ``start`` back onto the gait ``guess`` (its body state ``end_body`` at
    the end); ``line`` is the line's height above the fixed hand at the grasp point, ``slope``
    its rise per metre."""

    chain: LinkChain
    spacing: float
    u_max: float
    theta_max: float
    settings: PlannerSettings
    start: np.ndarray
    end_body: np.ndarray
    guess: SwingPlan
    line: float
    slope: float = 0.0

    def plan(self) -> SwingPlan:
        return plan_swing(
            self.chain, self.spacing, self.u_max, self.theta_max, self.settings, kind="replan",
            start=self.start, end_body=self.end_body, guess=self.guess, cache=False, line=self.line,
            slope=self.slope,
        )  # fmt: skip


def _plan(request: ReplanRequest) -> SwingPlan:
    """The call in the worker (module level: it is pickled)."""
    return request.plan()


_worker = WorkerSlot()


def submit(request: ReplanRequest) -> concurrent.futures.Future:
    """``request`` planned in this process's planner worker (started on first use)."""
    return _worker.submit(_plan, request)
