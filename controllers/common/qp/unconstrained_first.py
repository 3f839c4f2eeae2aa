"""The unconstrained-first shortcut over any backend that has H^-1: before the backend, the
unconstrained optimum ``x = -H^-1 q`` (``H^-1`` formed once) is checked against the bounds;
when it meets every one it is the QP's solution (the problem is convex and no constraint is
active), and the backend, with its update of A, is skipped. Otherwise the backend gets the
tick's data it has not been given yet and solves as usual."""

from __future__ import annotations

import time

import numpy as np

from controllers.common.qp.hessian import inverse_operator
from controllers.common.qp.types import QpResult, QpStatus


class UnconstrainedFirst:
    def __init__(self, inner, hessian, a):
        self.inner = inner
        self.unconstrained = inverse_operator(hessian)
        self.a = a.copy()
        self.q = np.zeros(a.shape[1])
        self.l = self.u = np.zeros(a.shape[0])
        self.pending: dict = {}  # data the backend has not been given yet

    def update(self, q, l, u, a_values) -> None:  # noqa: E741 (the QP's l)
        self.q, self.l, self.u = q, l, u
        if a_values is not None:
            self.a.data[:] = a_values
            self.pending["a_values"] = a_values

    def warm_start(self, x) -> None:
        self.pending["x"] = x

    def forget(self) -> None:
        self.pending.pop("x", None)  # the warm start; A's values not yet given still are
        self.inner.forget()

    def solve(self) -> QpResult:
        start = time.perf_counter()
        x = self.unconstrained(self.q)
        ax = self.a @ x
        if (ax >= self.l).all() and (ax <= self.u).all():
            return QpResult(
                QpStatus.SOLVED,
                "unconstrained optimum meets the bounds",
                0,
                time.perf_counter() - start,
                0.0,
                x,
                np.zeros(self.a.shape[0]),
                0.5 * float(self.q @ x),  # 0.5 x'Hx + q'x at x = -H^-1 q
            )
        self.inner.update(self.q, self.l, self.u, self.pending.pop("a_values", None))
        if "x" in self.pending:
            self.inner.warm_start(self.pending.pop("x"))
        return self.inner.solve()
