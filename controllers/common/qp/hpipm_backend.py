"""HPIPM (a Riccati-based interior-point method) through CasADi's ``conic`` interface, for a
QP in stage-wise form: the variables x_0, u_0, x_1, ..., x_N and, per stage, the gap rows then
the stage's own rows, whose sizes :class:`HpipmOptions` gives. It is told the stage sizes (its
structure detection reads the pattern, which the dense blocks of a stage-wise LMPC confuse);
the Hessian and A are passed as CasADi matrices of the fixed patterns, their values updated in
place. It also takes bounds on the variables, which fix x_0."""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cablesim.lazy import lazy_module
from controllers.common.qp.types import BIG, QpResult, QpStatus

ca = lazy_module("casadi")
sp = lazy_module("scipy.sparse")


@dataclass(frozen=True)
class HpipmOptions:
    stages: tuple  # (N, nx per stage, nu per stage, ng per stage)
    eps: float = 1e-6  # the residuals' tolerance
    max_iter: int = 200


class HpipmBackend:
    def __init__(self, hessian, a, options: HpipmOptions):
        n_stages, nx, nu, ng = options.stages
        h = sp.csc_matrix(hessian)
        h.sort_indices()
        self.h = ca.DM(ca.Sparsity(h.shape[0], h.shape[1], h.indptr.tolist(), h.indices.tolist()), h.data)
        self.a_sp = ca.Sparsity(a.shape[0], a.shape[1], a.indptr.tolist(), a.indices.tolist())
        self.a_values = np.array(a.data, dtype=float)
        self.solver = ca.conic(
            "qp_hpipm",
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

    def update(self, q, l, u, a_values) -> None:  # noqa: E741 (the QP's l)
        self.q, self.l, self.u = q, l, u
        if a_values is not None:
            self.a_values = a_values

    def bound_variables(self, lower, upper) -> None:
        self.lbx, self.ubx = lower, upper

    def warm_start(self, x) -> None:
        self.guess = x

    def forget(self) -> None:
        self.guess = None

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
