"""The brachiation NMPC's optimal control problem in CasADi (paper 001 eq. 5-19).

Multiple shooting over N stages, decision vector ordered stage by stage,
``w = [x_0, u_0, x_1, u_1, ..., x_{N-1}, u_{N-1}, x_N]`` with x = [theta; theta_dot], so that
fatrop's structure detection sees one stage's variables and constraints together. Parameters
``p = [x_meas (6), target (2), dt]``: the measured state, the target grasp point relative to the
fixed hand, and the stage length (fixed to the control period for the paper's problem,
shrinking towards the planned catch time for the swing problem).

Constraints: x_0 = x_meas (eq. 10), x_{k+1} = F(x_k, u_k) (eq. 11, explicit Euler of eq. 3 as
in eq. 18, or RK4), |u| <= u_max as variable bounds (eq. 13, 20). The joint bounds
|theta_i| <= theta_max (eq. 12, 21) and "free hand not above the line" are soft: a quadratic
penalty on the violation, so a post-grasp state outside them keeps the problem feasible
(the plant's own stop on theta2 is in the MJCF).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cablesim.codegen import CompiledFunction, compile_function
from cablesim.errors import SolverError
from cablesim.interrupt import solver_section
from cablesim.lazy import lazy_module
from cablesim.robots.brachiation.dynamics import LinkChain, free_hand_position
from cablesim.robots.brachiation.dynamics_symbolic import NX, hand_velocity, step_function
from controllers.common.solver_guard import GuardedSolver

if TYPE_CHECKING:
    import casadi as ca
else:
    ca = lazy_module("casadi")


@dataclass(frozen=True)
class OcpWeights:
    """Cost weights. Stage cost (eq. 19) ``q |e_k|^2 + r u_{k-1}^2`` for k = 1..N, times dt
    when ``time_weighted``; terminal ``terminal_weight |e_N|^2 + terminal_velocity_weight |e_N'|^2``."""

    q: float
    r: float
    terminal_weight: float = 0.0
    terminal_velocity_weight: float = 0.0
    time_weighted: bool = False
    soft_weight: float = 1e4  # on squared violations of the soft bounds


@dataclass
class Ocp:
    """A built NLP; ``solve`` returns (solution dict with x, f, lam_g, solver stats)."""

    n: int
    nlp: dict
    solver: ca.Function
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    warm_solver: ca.Function | None = None  # used when multipliers are passed in (a warm start)
    guard: GuardedSolver | None = None  # runs the solver in a worker with a wall-time limit
    compiled: CompiledFunction | None = None  # the whole solver as generated C (sqpmethod + qrqp)
    warm_compiled: CompiledFunction | None = None
    tol: float = 1e-6

    def guard_with(self, timeout_s: float) -> None:
        bounds = {"lbx": self.lbw, "ubx": self.ubw, "lbg": self.lbg, "ubg": self.ubg}
        self.guard = GuardedSolver(self.solver, timeout_s, fixed=bounds)

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """States (N+1, 6) and inputs (N,) from the stage-ordered decision vector."""
        w = np.asarray(w, dtype=float).ravel()
        stride = NX + 1
        xs = np.array([w[k * stride : k * stride + NX] for k in range(self.n + 1)])
        us = np.array([w[k * stride + NX] for k in range(self.n)])
        return xs, us

    def pack(self, xs: np.ndarray, us: np.ndarray) -> np.ndarray:
        parts = []
        for k in range(self.n):
            parts.extend([xs[k], [us[k]]])
        parts.append(xs[self.n])
        return np.concatenate(parts)

    def compile(self, tol: float) -> None:
        """The solvers as generated C (cached); without a C compiler they stay interpreted."""
        self.compiled = compile_function(self.solver)
        if self.compiled is not None and self.warm_solver is not None:
            self.warm_compiled = compile_function(self.warm_solver)
        self.tol = tol

    def solve(self, w0: np.ndarray, p: np.ndarray, lam_g0: np.ndarray | None = None):
        """One solve from the guess ``w0``; with ``lam_g0`` (a warm start) by the warm solver
        when there is one, and by the main solver again if that one fails."""
        args = {"x0": w0, "p": p}
        warm = lam_g0 is not None and self.warm_solver is not None
        if lam_g0 is not None:
            args["lam_g0"] = lam_g0
        if self.compiled is not None:
            warm_compiled = self.warm_compiled if warm else None
            return self._with_retry(warm_compiled, self.compiled, args, self._solve_compiled)
        if self.guard is None:
            warm_solver = self.warm_solver if warm else None
            return self._with_retry(warm_solver, self.solver, args, self._solve_interpreted)
        sol, stats = self.guard(**args)
        if sol is None:  # timed out: a solution of NaNs, which the caller treats as failed
            sol = {"x": np.full(self.lbw.size, np.nan), "f": np.nan, "lam_g": np.full(self.lbg.size, np.nan)}
        return sol, stats

    @staticmethod
    def _with_retry(first, fallback, args: dict, run):
        """``run(first, args)``, and ``run(fallback, args)`` when there is no first or it fails;
        the wall time reported is that of both."""
        spent = 0.0
        if first is not None:
            sol, stats = run(first, args)
            if stats.get("success", False):
                return sol, stats
            spent = float(stats.get("t_wall_total", 0.0))
        sol, stats = run(fallback, args)
        return sol, {**stats, "t_wall_total": spent + float(stats.get("t_wall_total", 0.0))}

    def _solve_interpreted(self, solver: ca.Function, args: dict):
        with solver_section():  # SIGINT / SIGTERM abort the solve and stop the run
            sol = solver(**args, lbx=self.lbw, ubx=self.ubw, lbg=self.lbg, ubg=self.ubg)
        return sol, solver.stats()

    def _solve_compiled(self, compiled: CompiledFunction, args: dict):
        """The generated solver keeps no statistics: its answer counts as converged when it is
        finite and meets every constraint to 100 times the tolerance."""
        start = time.perf_counter()
        lam_g0 = args.get("lam_g0", 0.0)
        try:
            out = compiled.call_flat(
                args["x0"], args["p"], self.lbw, self.ubw, self.lbg, self.ubg, 0.0, lam_g0
            )
        except SolverError:  # the generated solver returned an error: a failed solve
            nan = {"x": np.full(self.lbw.size, np.nan), "f": np.nan, "lam_g": np.full(self.lbg.size, np.nan)}
            failed = {"success": False, "return_status": "generated sqpmethod failed", "iter_count": 0}
            return nan, {**failed, "t_wall_total": time.perf_counter() - start}
        wall = time.perf_counter() - start
        names = ("x", "f", "g", "lam_x", "lam_g", "lam_p")
        sol = {k: v.copy() for k, v in zip(names, out, strict=True)}
        g = sol["g"]
        residual = float(np.max(np.maximum(self.lbg - g, 0) + np.maximum(g - self.ubg, 0), initial=0.0))
        success = bool(np.all(np.isfinite(sol["x"])) and residual <= 100 * self.tol)
        status = "generated sqpmethod" if success else f"generated sqpmethod, residual {residual:.2g}"
        return sol, {"success": success, "return_status": status, "iter_count": 0, "t_wall_total": wall}


def gauss_newton_hessian(nlp: dict, residuals: ca.SX) -> ca.Function:
    """Hessian of the Lagrangian approximated by 2 lam_f J'J (J: the residuals' Jacobian),
    dropping the second derivatives of the residuals and of the dynamics."""
    w, p = nlp["x"], nlp["p"]
    lam_f = ca.SX.sym("lam_f")
    lam_g = ca.SX.sym("lam_g", nlp["g"].shape[0])
    jac = ca.jacobian(residuals, w)
    hess = ca.triu(2 * lam_f * ca.mtimes(jac.T, jac))
    return ca.Function(
        "nlp_hess_l", [w, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
    )


@dataclass(frozen=True)
class OcpProblem:
    """What shapes the NLP: the chain of the fixed hand, N stages, the weights, the prediction
    model (integrator and its substeps per stage), the torque and joint bounds, the solver."""

    chain: LinkChain
    n: int
    weights: OcpWeights
    integrator: str
    substeps: int
    u_max: float
    theta_max: float
    solver: str


def build_ocp(
    problem: OcpProblem,
    solver_options: dict,
    hessian: str = "exact",
    warm_options: dict | None = None,
) -> Ocp:
    """The multiple-shooting NLP of eq. (9)-(13) with cost (19) and the soft bounds; its cost
    is a sum of squared residuals, so ``hessian="gauss-newton"`` can replace the exact one.
    ``warm_options``: a second solver of the same NLP, with these options, for warm starts."""
    chain, n, weights, u_max, theta_max = (
        problem.chain, problem.n, problem.weights, problem.u_max, problem.theta_max,
    )  # fmt: skip
    integrator, substeps, solver = problem.integrator, problem.substeps, problem.solver
    step = step_function(chain, integrator, substeps)
    p = ca.SX.sym("p", NX + 3)
    x_meas, target, dt = p[:NX], p[NX : NX + 2], p[NX + 2]
    w, g, lbw, ubw, lbg, ubg, equality = [], [], [], [], [], [], []
    xs = [ca.SX.sym(f"x{k}", NX) for k in range(n + 1)]
    us = [ca.SX.sym(f"u{k}") for k in range(n)]
    inf = np.inf

    def soft(theta):
        """Residuals of the soft bounds: |theta_i| <= theta_max, hand not above the line."""
        hand = free_hand_position(chain, theta, ca)
        over = ca.fmax(0, ca.fabs(theta) - theta_max)
        return np.sqrt(weights.soft_weight) * ca.vertcat(over, ca.fmax(0, hand[1])), hand

    residuals = []  # the cost is their sum of squares
    for k in range(n):
        w += [xs[k], us[k]]
        lbw += [-inf] * NX + [-u_max]
        ubw += [inf] * NX + [u_max]
        g.append(xs[k + 1] - step(xs[k], us[k], dt))  # the gap first (fatrop's stage order)
        lbg += [0.0] * NX
        ubg += [0.0] * NX
        equality += [True] * NX
        if k == 0:
            g.append(xs[0] - x_meas)
            lbg += [0.0] * NX
            ubg += [0.0] * NX
            equality += [True] * NX
        penalty, hand = soft(xs[k + 1][:3])
        scale = ca.sqrt(dt) if weights.time_weighted else 1.0
        residuals += [
            scale * np.sqrt(weights.q) * (hand - target),
            scale * np.sqrt(weights.r) * us[k],
            penalty,
        ]
    w.append(xs[n])
    lbw += [-inf] * NX
    ubw += [inf] * NX
    theta_n, rate_n = xs[n][:3], xs[n][3:]
    residuals += [
        np.sqrt(weights.terminal_weight) * (free_hand_position(chain, theta_n, ca) - target),
        np.sqrt(weights.terminal_velocity_weight) * hand_velocity(chain, theta_n, rate_n),
    ]
    res = ca.vertcat(*residuals)
    cost = ca.sumsqr(res)
    nlp = {"x": ca.vertcat(*w), "p": p, "f": cost, "g": ca.vertcat(*g)}
    opts = dict(solver_options)
    if hessian == "gauss-newton":
        opts["hess_lag"] = gauss_newton_hessian(nlp, res)
    if solver == "fatrop":
        opts.setdefault("structure_detection", "auto")
        opts["equality"] = equality
    nlpsol = ca.nlpsol("nmpc", solver, nlp, opts)
    warm = None if warm_options is None else ca.nlpsol("nmpc_warm", solver, nlp, {**opts, **warm_options})
    lo_w, hi_w, lo_g, hi_g = (np.array(b, float) for b in (lbw, ubw, lbg, ubg))
    return Ocp(n, nlp, nlpsol, lo_w, hi_w, lo_g, hi_g, warm_solver=warm)


def solver_options(solver: str, max_iter: int, tol: float, max_wall_time: float | None) -> dict:
    """Quiet, bounded options for each supported NLP solver. A NaN in an evaluation (a diverged
    iterate) fails the solve, which the controller counts and reports in its status; CasADi's own
    warning about it is not printed."""
    quiet = {"print_time": False, "show_eval_warnings": False}
    if solver == "ipopt":
        opts = {
            **quiet,
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter,
            "ipopt.tol": tol,
            "ipopt.acceptable_tol": 10 * tol,
            "ipopt.warm_start_init_point": "yes",
            "ipopt.mu_init": 1e-3,
            "expand": True,
        }
        if max_wall_time is not None:
            opts["ipopt.max_wall_time"] = max_wall_time
        return opts
    if solver == "fatrop":
        return {
            **quiet,
            "expand": True,
            "fatrop": {"print_level": 0, "max_iter": max_iter, "tol": tol},
        }
    if solver == "sqpmethod":
        return {
            **quiet,
            "qpsol": "qrqp",
            "expand": True,
            "print_header": False,
            "print_iteration": False,
            "print_status": False,
            "max_iter": max_iter,
            "tol_pr": tol,
            "tol_du": tol,
            "convexify_strategy": "eigen-clip",
            "qpsol_options": {"print_iter": False, "print_header": False, "error_on_fail": False},
        }
    raise ValueError(f"unknown NLP solver {solver!r}")
