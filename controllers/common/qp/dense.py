"""A small dense QP solved once (a real-time iteration's step, built anew each tick):

    minimize 0.5 x' H x + f' x   subject to   lower <= x <= upper,  row_lower <= G x <= row_upper

by DAQP, whose simple bounds take the box without rows. A caller's fallbacks (a looser problem
when this one is infeasible) are its own: it reads the result's status."""

from __future__ import annotations

import time

import numpy as np

from cablesim.lazy import lazy_module
from controllers.common.qp.daqp_backend import daqp_status
from controllers.common.qp.types import QpResult, QpStatus

daqp = lazy_module("daqp")


def solve_dense(
    hessian: np.ndarray,
    linear: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    rows: np.ndarray | None = None,
    row_lower: np.ndarray | None = None,
    row_upper: np.ndarray | None = None,
) -> QpResult:
    """The QP of the module docstring (no rows: the box alone); ``x`` is None unless solved."""
    n = linear.size
    if rows is None:
        rows, row_lower, row_upper = np.zeros((0, n)), np.zeros(0), np.zeros(0)
    start = time.perf_counter()
    x, fval, exitflag, info = daqp.solve(
        hessian, linear, rows, np.concatenate([upper, row_upper]), np.concatenate([lower, row_lower])
    )
    status = daqp_status(exitflag)
    solved = status == QpStatus.SOLVED
    return QpResult(
        status,
        f"exitflag {int(exitflag)}",
        int(info.get("iterations", 0)),
        time.perf_counter() - start,
        0.0,
        np.asarray(x, dtype=float) if solved else None,
        np.asarray(info["lam"], dtype=float) if solved and "lam" in info else None,
        float(fval),
    )
