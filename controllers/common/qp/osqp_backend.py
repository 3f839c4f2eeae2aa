"""OSQP (ADMM on the sparse KKT system): an update of A refactors it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cablesim.lazy import lazy_module
from controllers.common.qp.hessian import KroneckerHessian
from controllers.common.qp.types import BIG, QpResult, QpStatus

osqp = lazy_module("osqp")
sp = lazy_module("scipy.sparse")


@dataclass(frozen=True)
class OsqpOptions:
    eps: float = 1e-5  # absolute and relative tolerance
    max_iter: int = 4000


class OsqpBackend:
    STATUS = {
        "OSQP_SOLVED": QpStatus.SOLVED,
        "OSQP_SOLVED_INACCURATE": QpStatus.INACCURATE,
        "OSQP_PRIMAL_INFEASIBLE": QpStatus.INFEASIBLE,
        "OSQP_PRIMAL_INFEASIBLE_INACCURATE": QpStatus.INFEASIBLE,
        "OSQP_DUAL_INFEASIBLE": QpStatus.INFEASIBLE,
        "OSQP_DUAL_INFEASIBLE_INACCURATE": QpStatus.INFEASIBLE,
        "OSQP_MAX_ITER_REACHED": QpStatus.MAX_ITER,
    }

    def __init__(self, hessian, a, options: OsqpOptions):
        if isinstance(hessian, KroneckerHessian):
            hessian = hessian.dense()
        self.hessian, self.a, self.options = hessian, a, options
        self.a_values: np.ndarray | None = None  # A's values last given, in its CSC order
        self.forget()

    def forget(self) -> None:
        """A new workspace: OSQP keeps its last iterate and its step size. Set up on the first
        A, whose values fix OSQP's scaling, then given A's last values, as the solver was."""
        a, options = self.a, self.options
        m, n = a.shape
        self.prob = osqp.OSQP()
        self.prob.setup(
            sp.triu(sp.csc_matrix(self.hessian), format="csc"),
            np.zeros(n),
            a,
            -np.full(m, BIG),
            np.full(m, BIG),
            eps_abs=options.eps,
            eps_rel=options.eps,
            max_iter=options.max_iter,
            warm_starting=True,
            polishing=False,
            verbose=False,
        )
        if self.a_values is not None:
            self.prob.update(Ax=self.a_values)

    def update(self, q, l, u, a_values) -> None:  # noqa: E741 (the QP's l)
        if a_values is None:
            self.prob.update(q=q, l=l, u=u)
        else:
            self.a_values = np.array(a_values, dtype=float)
            self.prob.update(q=q, l=l, u=u, Ax=a_values)

    def warm_start(self, x) -> None:
        self.prob.warm_start(x=x)

    def solve(self) -> QpResult:
        res = self.prob.solve(raise_error=False)
        name = osqp.SolverStatus(res.info.status_val).name
        status = self.STATUS.get(name, QpStatus.FAILED)
        good = status in (QpStatus.SOLVED, QpStatus.INACCURATE)
        return QpResult(
            status,
            res.info.status,
            int(res.info.iter),
            float(res.info.solve_time),
            float(res.info.update_time),
            res.x if good else None,
            res.y if good else None,
            float(res.info.obj_val),
        )
