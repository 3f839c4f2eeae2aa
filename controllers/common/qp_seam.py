"""A QP-solver seam for MPC: a QP of fixed sparsity is built once, its vectors and constraint
values updated each tick, and solved; every backend returns the same normalized result.

    minimize 0.5 x' H x + q' x   subject to   l <= A x <= u

``H`` is constant. ``A`` keeps the sparsity pattern it was built with: values are updated in
the pattern's CSC order (:meth:`QpSolver.update`), and values of another length (a different
sparsity) are refused with a :class:`QpSeamError`.

Backends (``controller.qp_solver``): ``osqp`` (ADMM on the sparse KKT system; an update of A
refactors it) and ``daqp`` (a dual active-set method, given the problem in least-distance form
with the Hessian's Cholesky factor formed once, warm-started from the last active set: no
factorization per tick, which suits small dense MPC QPs) and ``hpipm`` (HPIPM's Riccati-based
interior-point method through CasADi's ``conic`` interface, for a QP in stage-wise form: the
variables x_0, u_0, x_1, ..., x_N and, per stage, the gap rows then the stage's own rows, whose
sizes ``QpOptions.stages`` gives; it also takes bounds on the variables, which fix x_0).

A Hessian that is a :class:`KroneckerHessian` (``kron(base, I_b)``: identical, decoupled
channels, as the LMPC's six outputs) is used through its base: its inverse, its Cholesky
factor and the products with them cost O(n^2 / b) instead of O(n^2).

``QpOptions.working_set`` (``daqp``): the backend solves with a working set of at most that
many constraint rows (the rows active at the last solve and those the current candidate
violates), checks every row at its answer and adds the violated ones until none is: the
answer of the full problem (convex: the rows left out are inactive at it), at the cost of the
rows it needed instead of all of them. A working set that outgrows it doubles it.

``QpOptions.unconstrained_first``: before any backend, the unconstrained optimum ``x = -H^-1 q``
(``H^-1`` formed once) is checked against the bounds; when it meets every one it is the QP's
solution (the problem is convex and no constraint is active), and the backend, with its update
of A, is skipped. Otherwise the backend gets the tick's data and solves as usual.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np

from cablesim.errors import SolverError
from cablesim.lazy import lazy_module

osqp = lazy_module("osqp")
sp = lazy_module("scipy.sparse")
linalg = lazy_module("scipy.linalg")
daqp = lazy_module("daqp")
ca = lazy_module("casadi")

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
    stages: tuple | None = None  # hpipm: (N, nx per stage, nu per stage, ng per stage)
    working_set: int = 0  # daqp: at most this many rows at once (0: every row)


@dataclass(frozen=True)
class KroneckerHessian:
    """H = kron(base, I_block): ``block`` identical, decoupled channels (variables ordered
    stage-major, the channel index inner)."""

    base: np.ndarray
    block: int
    inverse: np.ndarray = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "inverse", np.linalg.inv(self.base))

    @property
    def shape(self) -> tuple[int, int]:
        n = self.base.shape[0] * self.block
        return n, n

    def dense(self) -> np.ndarray:
        return np.kron(self.base, np.eye(self.block))


class _Factor:
    """R^-1 of H = R'R (upper Cholesky factor R) as an operator; for a KroneckerHessian,
    kron(R_1^-1, I_b) through the base's factor R_1."""

    def __init__(self, hessian):
        kron = isinstance(hessian, KroneckerHessian)
        base, self.block = (hessian.base, hessian.block) if kron else (hessian, 1)
        upper = np.linalg.cholesky(base).T
        self.r_inv = np.ascontiguousarray(linalg.solve_triangular(upper, np.eye(base.shape[0])))
        self.r_inv_t = np.ascontiguousarray(self.r_inv.T)
        self.r_inv_full = (
            np.ascontiguousarray(np.kron(self.r_inv, np.eye(self.block))) if kron else self.r_inv
        )

    def apply(self, w: np.ndarray) -> np.ndarray:
        """R^-1 w."""
        return (self.r_inv @ w.reshape(-1, self.block)).ravel()

    def apply_t(self, q: np.ndarray) -> np.ndarray:
        """R^-T q."""
        return (self.r_inv_t @ q.reshape(-1, self.block)).ravel()

    def rows(self, a, rows: np.ndarray | None = None) -> np.ndarray:
        """(A R^-1)[rows] (every row: None) for a sparse A: a sparse-dense product that reads
        R^-1 only where the rows have nonzeros."""
        return np.asarray((a if rows is None else a[rows]) @ self.r_inv_full)


class QpSolver:
    """The seam: ``QpSolver(backend, H, A_pattern, options)``; ``update``, ``warm_start``,
    ``solve``. ``A_pattern`` is a scipy CSC matrix whose pattern is kept for good."""

    def __init__(self, backend: str, hessian: np.ndarray, a_pattern, options: QpOptions = QpOptions()):
        if backend not in BACKENDS:
            raise QpSeamError(f"unknown QP solver '{backend}'; choose one of: {', '.join(BACKENDS)}")
        if (backend == "hpipm") != (options.stages is not None):
            raise QpSeamError("the stage sizes (QpOptions.stages) go with the hpipm backend only")
        if backend == "hpipm" and options.unconstrained_first:
            raise QpSeamError("unconstrained_first needs H^-1, which the stage-wise form does not form")
        if options.working_set and backend != "daqp":
            raise QpSeamError("a working set (QpOptions.working_set) is a daqp option")
        self.name = backend
        a = sp.csc_matrix(a_pattern)
        a.sort_indices()
        self.shape = a.shape
        self.nnz = a.nnz
        if not (sp.issparse(hessian) or isinstance(hessian, KroneckerHessian)):
            hessian = np.asarray(hessian, dtype=float)
        self.impl = BACKENDS[backend](hessian, a, options)
        self.q = np.zeros(a.shape[1])
        self.l = -np.full(a.shape[0], BIG)
        self.u = np.full(a.shape[0], BIG)
        self.first = options.unconstrained_first
        if self.first:
            self.unconstrained = self._unconstrained_solve(hessian)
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

    @staticmethod
    def _unconstrained_solve(hessian):
        """q -> -H^-1 q (H^-1 formed once; for a KroneckerHessian, its base's)."""
        if isinstance(hessian, KroneckerHessian):
            inverse, block = hessian.inverse, hessian.block
            return lambda q: -(inverse @ q.reshape(-1, block)).ravel()
        inverse = np.linalg.inv(hessian)
        return lambda q: -(inverse @ q)

    def bound_variables(self, lower: np.ndarray, upper: np.ndarray) -> None:
        """Bounds on the variables themselves (hpipm only: they fix a stage-wise QP's x_0)."""
        if not hasattr(self.impl, "bound_variables"):
            raise QpSeamError(f"the {self.name} backend takes no variable bounds; write them as rows of A")
        self.impl.bound_variables(np.asarray(lower, float), np.asarray(upper, float))

    def warm_start(self, x: np.ndarray) -> None:
        if self.first:
            self.pending["x"] = np.asarray(x, dtype=float)
        else:
            self.impl.warm_start(np.asarray(x, dtype=float))

    def solve(self) -> QpResult:
        if not self.first:
            return self.impl.solve()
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
        if isinstance(hessian, KroneckerHessian):
            hessian = hessian.dense()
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

    DAQP then works with an identity Hessian, and an update of A costs the product A R^-1 of
    the rows it is given instead of DAQP's own dense A R^-1 and factorization work; the active
    set of the last solve is its warm start. With ``working_set`` it is given only the rows of
    the working set (module docstring), each in a slot it keeps while it stays in the set, so
    that DAQP's warm-start indices still name the same rows; empty slots hold an inactive
    copy of the first unit row."""

    EXIT = {1: QpStatus.SOLVED, 2: QpStatus.SOLVED, -1: QpStatus.INFEASIBLE, -4: QpStatus.MAX_ITER}
    TOL = 1e-6  # DAQP's primal tolerance: a row this far outside its bounds is violated

    def __init__(self, hessian, a, options: QpOptions):
        self.factor = _Factor(hessian)
        pattern = sp.csc_matrix(a)
        pattern.sort_indices()
        slots = pattern.copy()
        slots.data = np.arange(pattern.nnz, dtype=float)
        slots = slots.tocsr()
        slots.sort_indices()
        self.csc_to_csr = slots.data.astype(int)  # CSR position k holds CSC value csc_to_csr[k]
        self.a = pattern.tocsr()
        self.a.sort_indices()
        self.n = a.shape[1]
        self.capacity = min(options.working_set, a.shape[0]) if options.working_set else a.shape[0]
        self.options = options
        self.model = self._model(self.capacity)
        self.slots: list[int | None] = [None] * self.capacity  # the row in each slot
        self.every = list(range(a.shape[0]))
        self.q = np.zeros(self.n)
        self.l, self.u = -np.full(a.shape[0], BIG), np.full(a.shape[0], BIG)
        self.update_time = 0.0

    def _model(self, rows: int):
        model = daqp.Model()
        filler = np.zeros((rows, self.n))
        filler[:, 0] = 1.0
        no_bound = np.full(rows, BIG)
        flag, _ = model.setup(np.eye(self.n), np.zeros(self.n), filler, no_bound, -no_bound)
        if flag < 0:
            raise QpSeamError(f"DAQP refused the problem at setup (exitflag {flag})")
        model.settings = {"iter_limit": self.options.max_iter}
        return model

    def update(self, q, l, u, a_values) -> None:  # noqa: E741
        start = time.perf_counter()
        self.q, self.l, self.u = q, l, u
        if a_values is not None:
            self.a.data[:] = a_values[self.csc_to_csr]
        self.update_time = time.perf_counter() - start

    def warm_start(self, x) -> None:
        """DAQP warm-starts from the previous active set, kept in its workspace."""

    def _violated(self, x: np.ndarray) -> np.ndarray:
        ax = self.a @ x
        return np.flatnonzero((ax < self.l - self.TOL) | (ax > self.u + self.TOL))

    def _empty(self, size: int):
        """A block of ``size`` inactive slots: the first unit row, no bounds."""
        block = np.zeros((size, self.n))
        block[:, 0] = 1.0
        return block, np.full(size, BIG), -np.full(size, BIG)

    def _place(self, slot_rows: list[tuple[int, int]]) -> None:
        """Put these (slot, row) pairs' rows of A R^-1 and bounds into the block."""
        if slot_rows:
            slots, rows = (list(t) for t in zip(*slot_rows, strict=True))
            self.block[slots] = self.factor.rows(self.a, np.asarray(rows))
            self.upper[slots], self.lower[slots] = self.u[rows], self.l[rows]

    def _solve_block(self, f: np.ndarray):
        self.model.update(f=f, A=self.block, bupper=self.upper, blower=self.lower)
        return self.model.solve()

    def solve(self) -> QpResult:
        start = time.perf_counter()
        f = self.factor.apply_t(self.q)
        if not self.options.working_set:  # every row, every tick
            self.block, self.upper, self.lower = self.factor.rows(self.a), self.u, self.l
            return self._result(self._solve_block(f), self.every, f, start)
        slots = self.slots
        self.block, self.upper, self.lower = self._empty(len(slots))
        self._place([(k, r) for k, r in enumerate(slots) if r is not None])  # kept from the last tick
        x = self.factor.apply(-f)  # the unconstrained optimum
        answer, iterations = None, 0
        while True:
            present = {r for r in slots if r is not None}
            violated = self._violated(x)
            new = [int(r) for r in violated if r not in present]
            if not len(violated) or (answer is not None and not new):  # the rows in the set: DAQP's
                break
            free = [k for k, r in enumerate(slots) if r is None]
            if len(new) > len(free):  # the working set outgrows its model: one twice as large
                size = min(self.a.shape[0], max(2 * len(slots), len(slots) - len(free) + len(new)))
                self.model = self._model(size)
                block, upper, lower = self._empty(size - len(slots))
                self.block = np.vstack([self.block, block])
                self.upper, self.lower = (
                    np.concatenate([self.upper, upper]),
                    np.concatenate([self.lower, lower]),
                )
                slots = self.slots = slots + [None] * (size - len(slots))
                free = [k for k, r in enumerate(slots) if r is None]
            placed = list(zip(free, new, strict=False))
            for k, r in placed:
                slots[k] = r
            self._place(placed)
            answer = self._solve_block(f)
            iterations += int(answer[3].get("iterations", 0))
            if self.EXIT.get(int(answer[2])) != QpStatus.SOLVED:
                break
            x = self.factor.apply(np.asarray(answer[0], dtype=float))
        result = self._result(answer, slots, f, start, iterations)
        bound = result.y is not None  # keep the rows that bound the answer in their slots
        self.slots = [r if bound and r is not None and result.y[r] != 0.0 else None for r in slots]
        return result

    def _result(self, answer, slots, f, start, iterations=None) -> QpResult:
        """The seam's result of a DAQP answer on the rows in ``slots`` (None: the unconstrained
        optimum, which met every row)."""
        if answer is None:
            x = self.factor.apply(-f)
            return QpResult(QpStatus.SOLVED, "unconstrained optimum meets every row", 0,
                            time.perf_counter() - start, self.update_time, x, np.zeros(self.a.shape[0]),
                            -0.5 * float(f @ f))  # fmt: skip
        w, fval, exitflag, info = answer
        iterations = int(info.get("iterations", 0)) if iterations is None else iterations
        status = self.EXIT.get(int(exitflag), QpStatus.FAILED)
        if status != QpStatus.SOLVED:
            return QpResult(status, f"exitflag {int(exitflag)}", iterations, time.perf_counter() - start,
                            self.update_time, None, None, float(fval))  # fmt: skip
        lam = np.asarray(info["lam"], dtype=float)
        if slots is self.every:
            y = lam
        else:
            y = np.zeros(self.a.shape[0])
            for k, r in enumerate(slots):
                if r is not None:
                    y[r] = lam[k]
        x = self.factor.apply(np.asarray(w, dtype=float))
        return QpResult(status, f"exitflag {int(exitflag)}", iterations, time.perf_counter() - start,
                        self.update_time, x, y, float(fval))  # fmt: skip


class _Hpipm:
    """HPIPM through CasADi's conic interface, told the stage sizes (its structure detection
    reads the pattern, which the dense blocks of a stage-wise LMPC confuse). The Hessian and
    A are passed as CasADi matrices of the fixed patterns, their values updated in place."""

    def __init__(self, hessian, a, options: QpOptions):
        n_stages, nx, nu, ng = options.stages
        h = sp.csc_matrix(hessian)
        h.sort_indices()
        self.h = ca.DM(ca.Sparsity(h.shape[0], h.shape[1], h.indptr.tolist(), h.indices.tolist()), h.data)
        self.a_sp = ca.Sparsity(a.shape[0], a.shape[1], a.indptr.tolist(), a.indices.tolist())
        self.a_values = np.array(a.data, dtype=float)
        self.solver = ca.conic(
            "qp_seam_hpipm",
            "hpipm",
            {"h": self.h.sparsity(), "a": self.a_sp},
            {
                "N": int(n_stages), "nx": list(nx), "nu": list(nu), "ng": list(ng),
                "error_on_fail": False, "print_problem": False, "print_time": False,
                "hpipm": {"mode": "speed", "iter_max": int(options.max_iter), "res_g_max": options.eps,
                          "res_b_max": options.eps, "res_d_max": options.eps, "res_m_max": options.eps},
            },
        )  # fmt: skip
        n = a.shape[1]
        self.q = np.zeros(n)
        self.l, self.u = -np.full(a.shape[0], BIG), np.full(a.shape[0], BIG)
        self.lbx, self.ubx = np.full(n, -np.inf), np.full(n, np.inf)
        self.guess: np.ndarray | None = None

    def update(self, q, l, u, a_values) -> None:  # noqa: E741
        self.q, self.l, self.u = q, l, u
        if a_values is not None:
            self.a_values = a_values

    def bound_variables(self, lower, upper) -> None:
        self.lbx, self.ubx = lower, upper

    def warm_start(self, x) -> None:
        self.guess = x

    def solve(self) -> QpResult:
        args = {"h": self.h, "g": self.q, "a": ca.DM(self.a_sp, self.a_values), "lba": self.l, "uba": self.u,
                "lbx": self.lbx, "ubx": self.ubx}  # fmt: skip
        if self.guess is not None:
            args["x0"] = self.guess
        start = time.perf_counter()
        out = self.solver(**args)
        wall = time.perf_counter() - start
        stats = self.solver.stats()
        solved = bool(stats.get("success", False))
        return QpResult(
            QpStatus.SOLVED if solved else QpStatus.FAILED,
            str(stats.get("return_status", "")),
            int(stats.get("iter_count", 0) or 0),
            wall,
            0.0,
            np.asarray(out["x"], dtype=float).ravel() if solved else None,
            np.asarray(out["lam_a"], dtype=float).ravel() if solved else None,
            float(out["cost"]),
        )


BACKENDS = {"osqp": _Osqp, "daqp": _Daqp, "hpipm": _Hpipm}
