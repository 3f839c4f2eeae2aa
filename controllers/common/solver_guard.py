"""A wall-time guard for an NLP solver that can hang (fatrop, after a diverging iterate, may
never return): each call runs in a forked worker process that already holds the built
solver; a call that outlives the limit kills the worker, starts a fresh one and reports
``guard_timeout``. A stop request (SIGINT / SIGTERM, :mod:`cablesim.interrupt`) kills the
worker within 50 ms and stops the run."""

from __future__ import annotations

import multiprocessing
import signal
import time

import numpy as np

from cablesim import interrupt

POLL_S = 0.05  # s between checks for a stop request while the worker solves
STATS_KEPT = ("return_status", "success", "iter_count", "t_wall_total")


def _serve(solver, fixed: dict, conn) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides; it kills this worker
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    while True:
        try:
            args = conn.recv()
        except EOFError:
            return
        sol = solver(**fixed, **args)
        stats = solver.stats()
        conn.send(
            (
                {k: np.asarray(v, dtype=float) for k, v in sol.items()},
                {k: stats[k] for k in STATS_KEPT if k in stats},
            )
        )


class GuardedSolver:
    """``fixed``: arguments that never change (the bounds), held by the worker."""

    def __init__(self, solver, timeout_s: float, fixed: dict | None = None):
        self.solver = solver
        self.fixed = dict(fixed or {})
        self.timeout_s = timeout_s
        self.timeouts = 0
        self._start()

    def _start(self) -> None:
        ctx = multiprocessing.get_context("fork")
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_serve, args=(self.solver, self.fixed, child), daemon=True)
        self.proc.start()
        child.close()

    def __call__(self, **args):
        """(solution dict, stats), or (None, stats with return_status 'guard_timeout')."""
        self.conn.send(args)
        deadline = time.monotonic() + self.timeout_s
        while time.monotonic() < deadline:
            if self.conn.poll(min(POLL_S, max(deadline - time.monotonic(), 0.0))):
                return self.conn.recv()
            if interrupt.requested() is not None:
                self.close()
                interrupt.check(float("nan"))
        self.timeouts += 1
        self.proc.kill()
        self.proc.join()
        self._start()
        return None, {"return_status": "guard_timeout", "success": False, "iter_count": 0}

    def close(self) -> None:
        self.conn.close()
        self.proc.kill()
        self.proc.join()
