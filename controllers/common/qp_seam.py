"""A QP-solver seam for MPC: a QP of fixed sparsity is built once, its vectors and constraint
values updated each tick, and solved; every backend returns the same normalized result.

    minimize 0.5 x' H x + q' x   subject to   l <= A x <= u

``H`` is constant. ``A`` keeps the sparsity pattern it was built with: values are updated in
the pattern's CSC order (:meth:`QpSolver.update`), and values of another length (a different
sparsity) are refused with a :class:`QpSeamError`.

Backends (``controller.qp_solver``): ``osqp`` (ADMM on the sparse KKT system; an update of A
refactors it) and ``daqp`` (a dual active-set method, given the problem in least-distance form
with the Hessian's Cholesky factor formed once, warm-started from the last active set: no
factorization per tick, which suits small dense MPC QPs).

``QpOptions.unconstrained_first``: before any backend, the unconstrained optimum ``x = -H^-1 q``
(``H^-1`` formed once) is checked against the bounds; when it meets every one it is the QP's
solution (the problem is convex and no constraint is active), and the backend, with its update
of A, is skipped. Otherwise the backend gets the tick's data and solves as usual.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from enum import StrEnum

import numpy as np

from cablesim.errors import SolverError
from cablesim.lazy import lazy_module

osqp = lazy_module("osqp")
sp = lazy_module("scipy.sparse")
linalg = lazy_module("scipy.linalg")
daqp = lazy_module("daqp")

BIG = 1e6  # |bound| used for "no bound" at setup


class QpSeamError(SolverError):
    """A QP update that does not fit the problem as built (e.g. a different sparsity)."""


class QpStatus(StrEnum):
    SOLVED = "solved"
    INACCURATE = "inaccurate"  # solved to a looser tolerance
    INFEASIBLE = "infeasible"
    MAX_ITER = "max_iter"
    FAILED = "failed"


@dataclass
class QpResult:
    status: QpStatus
    detail: str  # the backend's own words
    iterations: int
    solve_time_s: float  # the backend's own solve time
    update_time_s: float  # its time to take the new data (OSQP: the KKT refactorization)
    x: np.ndarray | None
    y: np.ndarray | None  # constraint multipliers
    objective: float  # 0.5 x'Hx + q'x

    @property
    def solved(self) -> bool:
        return self.status == QpStatus.SOLVED


@dataclass(frozen=True)
class QpOptions:
    eps: float = 1e-5
    max_iter: int = 4000
    unconstrained_first: bool = False


class QpSolver:
    """The seam: ``QpSolver(backend, H, A_pattern, options)``; ``update``, ``warm_start``,
    ``solve``. ``A_pattern`` is a scipy CSC matrix whose pattern is kept for good."""

    def __init__(self, backend: str, hessian: np.ndarray, a_pattern, options: QpOptions = QpOptions()):
        if backend not in BACKENDS:
            raise QpSeamError(f"unknown QP solver '{backend}'; choose one of: {', '.join(BACKENDS)}")
        self.name = backend
        a = sp.csc_matrix(a_pattern)
        a.sort_indices()
        self.shape = a.shape
        self.nnz = a.nnz
        self.impl = BACKENDS[backend](np.asarray(hessian, dtype=float), a, options)
        self.q = np.zeros(a.shape[1])
        self.l = -np.full(a.shape[0], BIG)
        self.u = np.full(a.shape[0], BIG)
        self.first = options.unconstrained_first
        if self.first:
            self.h_inv = np.linalg.inv(np.asarray(hessian, dtype=float))
            self.a = a.copy()
            self.pending: dict = {}  # data the backend has not been given yet

    def update(self, q=None, l=None, u=None, a_values=None) -> None:  # noqa: E741 (the QP's l)
        """New vectors, and new values of A in its pattern's CSC order."""
        if a_values is not None and np.shape(a_values) != (self.nnz,):
            raise QpSeamError(
                f"A has {self.nnz} stored values in its fixed pattern; {np.size(a_values)} given "
                "would change the sparsity"
            )
        for name, value, size in (("q", q, self.shape[1]), ("l", l, self.shape[0]), ("u", u, self.shape[0])):
            if value is not None and np.shape(value) != (size,):
                raise QpSeamError(f"{name} needs {size} values, got {np.size(value)}")
        self.q = self.q if q is None else np.asarray(q, dtype=float)
        self.l = self.l if l is None else np.asarray(l, dtype=float)
        self.u = self.u if u is None else np.asarray(u, dtype=float)
        values = None if a_values is None else np.asarray(a_values, float)
        if not self.first:
            self.impl.update(self.q, self.l, self.u, values)
            return
        if values is not None:
            self.a.data[:] = values
            self.pending["a_values"] = values

    def warm_start(self, x: np.ndarray) -> None:
        if self.first:
            self.pending["x"] = np.asarray(x, dtype=float)
        else:
            self.impl.warm_start(np.asarray(x, dtype=float))

    def solve(self) -> QpResult:
        if not self.first:
            return self.impl.solve()
        start = time.perf_counter()
        x = -(self.h_inv @ self.q)
        ax = self.a @ x
        if (ax >= self.l).all() and (ax <= self.u).all():
            return QpResult(
                QpStatus.SOLVED,
                "unconstrained optimum meets the bounds",
                0,
                time.perf_counter() - start,
                0.0,
                x,
                np.zeros(self.shape[0]),
                0.5 * float(self.q @ x),  # 0.5 x'Hx + q'x at x = -H^-1 q
            )
        self.impl.update(self.q, self.l, self.u, self.pending.pop("a_values", None))
        if "x" in self.pending:
            self.impl.warm_start(self.pending.pop("x"))
        return self.impl.solve()


class _Osqp:
    STATUS = {
        "OSQP_SOLVED": QpStatus.SOLVED,
        "OSQP_SOLVED_INACCURATE": QpStatus.INACCURATE,
        "OSQP_PRIMAL_INFEASIBLE": QpStatus.INFEASIBLE,
        "OSQP_PRIMAL_INFEASIBLE_INACCURATE": QpStatus.INFEASIBLE,
        "OSQP_DUAL_INFEASIBLE": QpStatus.INFEASIBLE,
        "OSQP_DUAL_INFEASIBLE_INACCURATE": QpStatus.INFEASIBLE,
        "OSQP_MAX_ITER_REACHED": QpStatus.MAX_ITER,
    }

    def __init__(self, hessian, a, options: QpOptions):
        m, n = a.shape
        self.prob = osqp.OSQP()
        self.prob.setup(
            sp.triu(sp.csc_matrix(hessian), format="csc"),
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

    def update(self, q, l, u, a_values) -> None:  # noqa: E741
        if a_values is None:
            self.prob.update(q=q, l=l, u=u)
        else:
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


class _Daqp:
    """DAQP on the problem in least-distance form. With H = R'R (Cholesky, once) and x = R^-1 w:

        minimize 0.5 |w|^2 + (R^-T q)' w   subject to   l <= (A R^-1) w <= u

    DAQP then works with an identity Hessian, and an update of A costs one sparse-dense product
    A R^-1 instead of DAQP's own dense A R^-1 and factorization work; the active set of the
    last solve is its warm start."""

    EXIT = {1: QpStatus.SOLVED, 2: QpStatus.SOLVED, -1: QpStatus.INFEASIBLE, -4: QpStatus.MAX_ITER}

    def __init__(self, hessian, a, options: QpOptions):
        n = hessian.shape[0]
        upper = np.linalg.cholesky(hessian).T
        self.r_inv = np.ascontiguousarray(linalg.solve_triangular(upper, np.eye(n)))
        self.r_inv_t = np.ascontiguousarray(self.r_inv.T)
        self.a = a.copy()
        self.model = daqp.Model()
        flag, _ = self.model.setup(
            np.eye(n), np.zeros(n), self._ldp_rows(), np.full(a.shape[0], BIG), -np.full(a.shape[0], BIG)
        )
        if flag < 0:
            raise QpSeamError(f"DAQP refused the problem at setup (exitflag {flag})")
        self.model.settings = {"iter_limit": options.max_iter}
        self.update_time = 0.0

    def _ldp_rows(self) -> np.ndarray:
        return np.ascontiguousarray(self.a @ self.r_inv)

    def update(self, q, l, u, a_values) -> None:  # noqa: E741
        rows = None
        if a_values is not None:
            self.a.data[:] = a_values
            rows = self._ldp_rows()
        start = time.perf_counter()
        self.model.update(f=self.r_inv_t @ q, A=rows, bupper=u, blower=l)
        self.update_time = time.perf_counter() - start

    def warm_start(self, x) -> None:
        """DAQP warm-starts from the previous active set, kept in its workspace."""

    def solve(self) -> QpResult:
        start = time.perf_counter()
        w, fval, exitflag, info = self.model.solve()
        wall = time.perf_counter() - start
        status = self.EXIT.get(int(exitflag), QpStatus.FAILED)
        solved = status == QpStatus.SOLVED
        return QpResult(
            status,
            f"exitflag {int(exitflag)}",
            int(info.get("iterations", 0)),
            wall,
            self.update_time,
            self.r_inv @ np.asarray(w, dtype=float) if solved else None,
            np.asarray(info["lam"], dtype=float) if solved else None,
            float(fval),  # 0.5 |w|^2 + f'w = 0.5 x'Hx + q'x
        )


BACKENDS = {"osqp": _Osqp, "daqp": _Daqp}
