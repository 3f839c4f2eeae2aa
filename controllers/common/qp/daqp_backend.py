"""DAQP (a dual active-set method) on the problem in least-distance form. With H = R'R
(Cholesky, once) and x = R^-1 w:

    minimize 0.5 |w|^2 + (R^-T q)' w   subject to   l <= (A R^-1) w <= u

DAQP then works with an identity Hessian, and an update of A costs the product A R^-1 of the
rows it is given instead of DAQP's own dense A R^-1 and factorization work; the active set of
the last solve is its warm start: no factorization per tick, which suits small dense MPC QPs.
:class:`~controllers.common.qp.working_set.WorkingSet` gives it a subset of the rows at a time
(:meth:`DaqpBackend.solve_block`)."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cablesim.lazy import lazy_module
from controllers.common.qp.hessian import CholeskyFactor
from controllers.common.qp.types import BIG, QpError, QpResult, QpStatus

daqp = lazy_module("daqp")
sp = lazy_module("scipy.sparse")

EXIT = {1: QpStatus.SOLVED, 2: QpStatus.SOLVED, -1: QpStatus.INFEASIBLE, -4: QpStatus.MAX_ITER}


@dataclass(frozen=True)
class DaqpOptions:
    max_iter: int = 4000


def daqp_status(exitflag: int) -> QpStatus:
    return EXIT.get(int(exitflag), QpStatus.FAILED)


class DaqpBackend:
    """The whole problem, every row every tick (:meth:`solve`); or a block of rows that a wrapper
    chose (:meth:`new_model`, :meth:`block_rows`, :meth:`solve_block`)."""

    TOL = 1e-6  # DAQP's primal tolerance: a row this far outside its bounds is violated

    def __init__(self, hessian, a, options: DaqpOptions):
        self.factor = CholeskyFactor(hessian)
        self.a = sp.csr_matrix(a)
        self.a.sort_indices()
        pattern = sp.csc_matrix(a)
        pattern.sort_indices()
        slots = pattern.copy()
        slots.data = np.arange(pattern.nnz, dtype=float)
        slots = slots.tocsr()
        slots.sort_indices()
        self.csc_to_csr = slots.data.astype(int)  # CSR position k holds CSC value csc_to_csr[k]
        self.n, self.rows = a.shape[1], a.shape[0]
        self.options = options
        self.model = None  # built on the first full solve
        self.q = np.zeros(self.n)
        self.l, self.u = -np.full(self.rows, BIG), np.full(self.rows, BIG)
        self.update_time = 0.0

    def new_model(self, rows: int):
        """A DAQP workspace for ``rows`` constraint rows."""
        model = daqp.Model()
        filler = np.zeros((rows, self.n))
        filler[:, 0] = 1.0
        no_bound = np.full(rows, BIG)
        flag, _ = model.setup(np.eye(self.n), np.zeros(self.n), filler, no_bound, -no_bound)
        if flag < 0:
            raise QpError(f"DAQP refused the problem at setup (exitflag {flag})")
        model.settings = {"iter_limit": self.options.max_iter}
        return model

    def update(self, q, l, u, a_values) -> None:  # noqa: E741 (the QP's l)
        start = time.perf_counter()
        self.q, self.l, self.u = q, l, u
        if a_values is not None:
            self.a.data[:] = a_values[self.csc_to_csr]
        self.update_time = time.perf_counter() - start

    def warm_start(self, x) -> None:
        """DAQP warm-starts from the previous active set, kept in its workspace."""

    def forget(self) -> None:
        """A new workspace, without the last active set (set up now, not in the next solve)."""
        if self.model is not None:
            self.model = self.new_model(self.rows)

    def linear(self) -> np.ndarray:
        """R^-T q: the least-distance problem's linear term."""
        return self.factor.apply_t(self.q)

    def block_rows(self, rows: np.ndarray | None = None) -> np.ndarray:
        """(A R^-1) of these rows (None: every row)."""
        return self.factor.rows(self.a, rows)

    def violated(self, x: np.ndarray) -> np.ndarray:
        """The rows that ``x`` violates beyond DAQP's tolerance."""
        ax = self.a @ x
        return np.flatnonzero((ax < self.l - self.TOL) | (ax > self.u + self.TOL))

    def solve_block(self, model, f, block, upper, lower):
        """DAQP's answer (w, fval, exitflag, info) on one block of rows in ``model``."""
        model.update(f=f, A=block, bupper=upper, blower=lower)
        return model.solve()

    def solve(self) -> QpResult:
        start = time.perf_counter()
        if self.model is None:
            self.model = self.new_model(self.rows)
        f = self.linear()
        answer = self.solve_block(self.model, f, self.block_rows(), self.u, self.l)
        return self.result(answer, None, start)

    def result(self, answer, slots: list[int | None] | None, start: float, iterations=None) -> QpResult:
        """The normalized result of a DAQP answer on the rows in ``slots`` (None: every row)."""
        w, fval, exitflag, info = answer
        iterations = int(info.get("iterations", 0)) if iterations is None else iterations
        status = daqp_status(exitflag)
        elapsed = time.perf_counter() - start
        if status != QpStatus.SOLVED:
            return QpResult(status, f"exitflag {int(exitflag)}", iterations, elapsed, self.update_time,
                            None, None, float(fval))  # fmt: skip
        lam = np.asarray(info["lam"], dtype=float)
        if slots is None:
            y = lam
        else:
            y = np.zeros(self.rows)
            for k, r in enumerate(slots):
                if r is not None:
                    y[r] = lam[k]
        x = self.factor.apply(np.asarray(w, dtype=float))
        return QpResult(status, f"exitflag {int(exitflag)}", iterations, elapsed, self.update_time, x, y,
                        float(fval))  # fmt: skip
